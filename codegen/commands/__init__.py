"""Commands: the command line (``cli``) and one module per command. Nothing imports this package."""
