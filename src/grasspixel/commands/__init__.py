"""Sub-commands of ``grasspixel``: one module per command, each with ``register(subparsers)``.

A command module sets ``func`` on its parser with ``set_defaults(func=...)``; the function takes
the parsed arguments and returns an exit code (or None for 0).
"""
