"""varact.allocation (see the package docstring of varact)."""
