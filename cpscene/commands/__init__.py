"""Sub-commands of the cpscene CLI; each module exposes ``register(subparsers)``."""
