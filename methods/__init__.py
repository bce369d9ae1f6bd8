"""gslbench methods: the plugin interface (``methods.base``) and one module per built-in method."""
