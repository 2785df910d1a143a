"""fluidsim: how the data structure under a 2D fluid simulation decides its cost per frame."""
__version__ = "0.1.0"
