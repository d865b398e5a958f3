"""Jinja2 templates shipped with fundamental (installed as the data package fundamental.templates)."""
