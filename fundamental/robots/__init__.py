"""Numbers from geometry: kinematics, hands as chains of screws or URDFs, their contacts, and URDF
humanoids in a stance. Everything here produces the ``params`` of a model; nothing is symbolic."""
