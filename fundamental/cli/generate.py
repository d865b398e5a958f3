"""``fundamental codegen``: an embedded C evaluator of canonical-form blocks, from symbolic sizes
or from a robot's posture."""

from __future__ import annotations

import sys

from .. import files
from ..canonical import canonical_form
from ..errors import FundamentalError
from ..robots.embedded import GRASP_F_MIN, GRASP_MU
from .common import (
    CONTACT_FRICTION,
    FACETS,
    FORCE_BOUND,
    SEED,
    humanoid_flags,
    input_names,
    known_name,
    model_args,
    model_system,
    names,
    parse_sizes,
    parse_structure,
    stage,
)


def cmd_codegen(args) -> int:
    """``fundamental codegen``: generate a C evaluator."""
    import codegen
    from codegen.emit import check_name, check_request
    from codegen.folder import check_out_dir
    from codegen.graph import check_elements

    if args.name is not None:
        try:
            check_name(args.name)
            if args.forces:
                from codegen.forces import check_name as check_force_name

                check_force_name(args.name)
        except FundamentalError as e:  # the flag named, as every flag's refusal names it
            raise FundamentalError(f"--name: {e}") from None
    if not args.outputs.strip():
        raise FundamentalError("--outputs: empty; give named, all, or out:inp pairs")
    posture = bool(args.robot or args.example)
    if not posture and not args.sizes:
        raise FundamentalError("--sizes: required, unless --robot or --example gives them")
    if args.blocks and not posture:
        raise FundamentalError("--blocks: outputs of the posture kinematics; give --robot or --example too")
    if args.forces and not posture:
        raise FundamentalError("--forces: the force stage of a posture evaluator; give --robot (a humanoid or a "
                               "hand) or --example")
    stage_flags = [f for f, v in (("--cone", args.cone), ("--facets", args.facets), ("--mu", args.mu),
                                  ("--f-max", args.f_max)) if v is not None]
    if not args.forces and stage_flags:
        raise FundamentalError(f"{', '.join(stage_flags)}: options of the force stage; give --forces too")
    if args.mu is not None and args.model == "humanoid":
        raise FundamentalError("--mu: a grasp's friction coefficient; a humanoid's contacts carry their own")
    if args.f_max is not None and args.model == "humanoid":
        raise FundamentalError("--f-max: a grasp contact's largest normal force; a humanoid's contacts carry their own")
    if args.f_max is not None and not args.f_max > GRASP_F_MIN:
        raise FundamentalError(f"--f-max: {args.f_max:g} N is not above the smallest normal force, {GRASP_F_MIN:g} N")
    if args.forces == "margin" and args.model == "grasp" and args.f_max is None:
        raise FundamentalError("--f-max: the margin of a grasp's contacts grows without bound as the hand squeezes "
                               "harder; give the largest normal force per contact (N), e.g. --f-max 10")
    if args.cone == "exact" and args.facets is not None:
        raise FundamentalError("--facets: the facets of a friction pyramid; --cone exact has none")
    if args.contacts and not posture:
        raise FundamentalError("--contacts: the contacts of a robot's posture evaluator; give --robot too")
    sizes, structure = parse_sizes(args.sizes) if args.sizes else None, parse_structure(args.structure)
    blocks = tuple(names(args.blocks, "--blocks") or ())
    check_out_dir(args.out, args.force)  # before the derivation: a bad folder costs nothing
    kinematics = None
    if posture:
        from ..robots.posture import posture_blocks

        system, model = _posture_model(args)
        kinematics = posture_blocks(model)  # untold: what generate refuses of a posture evaluator needs it
    else:
        system = model_system(args)
        check_elements(system, sizes, "--sizes", structure=structure)  # C that could not be built: before the derivation
    check_request(system, input_names(args), sizes, structure, args.outputs, args.name, args.out, args.force,
                  kinematics, blocks, forces=args.forces, cone=args.cone, facets=args.facets, mu=args.mu,
                  f_max=args.f_max, seed=args.seed)  # generate's refusals, before the derivation and its stages
    files.folder(args.out, "--out")  # made now: a folder that cannot be made is refused before the work
    cf = canonical_form(system, input_names(args), progress=stage)
    command = "fundamental " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["codegen"] else None
    out = codegen.generate(cf, sizes=sizes, structure=structure,
                           outputs=args.outputs, name=args.name, out_dir=args.out, shape=args.shape,
                           seed=args.seed, force=args.force, command=command, kinematics=kinematics, blocks=blocks,
                           forces=args.forces, cone=args.cone, facets=args.facets, mu=args.mu,
                           f_max=args.f_max, progress=stage)
    meta = codegen.read_manifest(out)
    name = meta["name"]
    print(f"wrote {name}.h, {name}.c, test_{name}.c, CMakeLists.txt, Makefile, README.md"
          f"{f', {name}_forces.h, {name}_forces.c' if args.forces else ''}"
          f"{' and DAQP' if meta.get('forces', {}).get('sources') else ''} to {out}")
    print(f"inputs {', '.join(i['name'] for i in meta['inputs'])}")
    print(f"shape {meta['shape']}; outputs " + ", ".join(f"{o['name']} = M[{o['out']}, {o['inp']}]" if o["inp"]
                                                         else f"{o['name']} (the block {o['out']})"
                                                         for o in meta["outputs"]))
    print(f"build and test: make -C {out} check")
    return 0


def _posture_model(args):
    """The system and the Grasp or Stance a posture evaluator is generated from."""
    from ..robots.humanoid import HUMANOIDS, Humanoid
    from ..robots.urdf import HANDS
    from ..studies.examples import EXAMPLES, allegro_sphere

    if args.model == "humanoid-box":
        raise FundamentalError("--robot: posture evaluators cover grasp and humanoid, not humanoid-box")
    if args.model == "humanoid":
        if args.example:
            raise FundamentalError("--example: an example grasp; a humanoid takes --robot")
        robot = Humanoid(known_name(args.robot, HUMANOIDS, "--robot"))
        stance = robot.stance(robot.contact_set(names(args.contacts or "feet,hands", "--contacts")))
        return model_system(args), stance
    if humanoid_flags(args):
        raise FundamentalError(f"{', '.join(humanoid_flags(args))}: options of the humanoid model, not of grasp")
    fixed = [f for f, on in (("--levels", args.levels is not None), ("--planar", args.planar),
                             ("--object-jacobian", args.object_jacobian), ("--world-load", args.world_load)) if on]
    if fixed:
        raise FundamentalError(f"{', '.join(fixed)}: the grasp of --robot / --example fixes its model")
    if args.robot and args.example:
        raise FundamentalError("--robot and --example: give one")
    if args.example:
        if args.contacts:
            raise FundamentalError("--contacts: the example fixes its contacts; use --robot to choose them")
        from ..studies.examples import load

        grasp = load(known_name(args.example, EXAMPLES, "--example"))
    else:
        tips = names(args.contacts, "--contacts")
        grasp = allegro_sphere(robot=known_name(args.robot, HANDS, "--robot"), **({"tips": tips} if tips else {}))
    return grasp.system(preload=False if args.no_preload else None), grasp


def add(sub):
    """Register the codegen subcommand."""
    g = sub.add_parser("codegen", help="generate an embedded C evaluator of canonical-form blocks")
    model_args(g)
    g.add_argument("--sizes", help="e.g. n_c=12,n_q=16,n_s=2 (n_w follows --planar); required without --robot "
                                   "or --example, which fix them")
    g.add_argument("--robot", help="start from the posture: a hand (grasp: allegro_right_hand, allegro_left_hand) "
                                   "or a humanoid (humanoid: talos); the evaluator's inputs are then q, the object "
                                   "or base pose and f_0 (docs/theory/posture.md)")
    g.add_argument("--example", help="grasp: start from the posture of an example grasp (precision-grasp, "
                                     "power-grasp, allegro-sphere)")
    g.add_argument("--contacts", help="with --robot: a hand's contact frames (default the four fingertips; at least "
                                      "three hold the sphere, two leave it free to turn about their line), or a "
                                      "humanoid's contact sets (feet, soles, hands, knees, torso; default feet,hands)")
    g.add_argument("--blocks", help="with --robot / --example: blocks to output too, e.g. G,J,Q,U or G_b,J,J_g")
    g.add_argument("--structure", help="e.g. K_c=diagonal,K_q=symmetric,Q=zero (default dense)")
    g.add_argument("--outputs", default="named", help="named, all, or out:inp pairs such as f:sigma_r,u:w_e")
    g.add_argument("--name", help="C identifier prefix of the evaluator (default from the model: the robot's, the "
                   "example's or the model's name)")
    g.add_argument("--out", required=True, metavar="DIR", help="directory to write to")
    g.add_argument("--shape", choices=["sx", "mx", "kernel", "auto"], default="auto",
                   help="sx: flattened scalar code; mx: CasADi's kernel calls; kernel: fixed-size loop kernels the "
                        "compiler vectorizes; auto: sx unless too large, then kernel")
    g.add_argument("--seed", type=SEED, default=0, help="seed of the test program's reference instance")
    g.add_argument("--force", action="store_true", help="write into a directory holding other files")
    g.add_argument("--forces", choices=["min_norm", "margin"], help="with --robot or --example: add the force stage, "
                   "posture to contact forces: min_norm, the smallest forces the joints can produce within the cones "
                   "(DAQP vendored, over pyramids), or margin, the largest smallest margin (an interior point); a "
                   "grasp's are the hand's on the object in the contact frames, each contact pushing along its inward "
                   f"normal with at least {GRASP_F_MIN:g} N")
    g.add_argument("--cone", choices=["pyramid", "inner", "outer", "exact"],
                   help="with --forces: the friction cones, pyramids inside (pyramid, inner: the default) or around "
                        "(outer) them, or the exact second-order cones")
    g.add_argument("--facets", type=FACETS, help="with --forces: the pyramids' facets (3 to 64, default 4)")
    g.add_argument("--f-max", type=FORCE_BOUND, help="with --forces, a grasp: the largest normal force per contact "
                   "(N; default none, required with --forces margin, whose optimum it bounds)")
    g.add_argument("--mu", type=CONTACT_FRICTION, help=f"with --forces, a grasp: the contacts' friction coefficient "
                   f"(0 < mu <= 10, default {GRASP_MU:g}); a humanoid's contacts carry their own")
    g.set_defaults(func=cmd_codegen)
