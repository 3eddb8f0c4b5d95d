"""varact.guidance (see the package docstring of varact)."""
