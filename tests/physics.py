"""Helpers shared by the physics tests: run a shipped case with overrides
(the same helpers the validation suite uses)."""
from mpsflow.validation.simulate import fluid, shipped, start, vertical_line  # noqa: F401
