"""ancfgen: conventional finite elements → ANCF elements → compiled kernels → simulations."""
__version__ = "0.1.0"
