"""Mesh helpers, one per element family, all returning the mesh protocol of ``base``; boundary
conditions and loads on any of them in ``conditions``."""
