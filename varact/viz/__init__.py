"""varact.viz (see the package docstring of varact)."""
