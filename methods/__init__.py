"""gslbench methods: the plugin interface (``gslbench.methods.base``) and the built-in methods."""
