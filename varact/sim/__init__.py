"""varact.sim (see the package docstring of varact)."""
