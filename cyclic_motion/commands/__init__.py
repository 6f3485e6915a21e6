"""Command-line commands, one module per group (see cyclic_motion/cli.py)."""
