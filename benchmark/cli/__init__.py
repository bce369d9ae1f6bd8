"""The ``gslbench`` command line: parsing (``main``) and one module per command."""
