"""The model a user describes: nodes with ANCF coordinates, element sets, constraints, loads."""
from .model import ElementSet, Model

__all__ = ["ElementSet", "Model"]
