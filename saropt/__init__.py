"""saropt: mission planning for search-and-rescue robots with imperfect, non-identical sensors."""

__version__ = "0.1.0"
