"""allocenvs: control allocation in the action path of robot simulations."""

__version__ = "0.1.0"
