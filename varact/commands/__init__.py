"""Sub-commands of the ``varact`` command line (one module each: ``add_parser`` and ``run``)."""
