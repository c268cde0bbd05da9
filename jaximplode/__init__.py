"""jaximplode: differentiable simulation of the underwater implosion of thin-walled cylinders."""

__version__ = "0.1.0"
