"""Built-in element definitions. Each module defines ``ELEMENTS`` (a list of ElementSpec), exactly
as a user's prototype file does (see docs/custom_prototype.md)."""
