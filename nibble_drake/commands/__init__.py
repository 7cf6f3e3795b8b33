"""Sub-commands of the ``nibble-drake`` CLI, one module per command family.

Each module defines ``register(subparsers)``, which adds its parsers and sets
``handler`` to a function ``handler(args) -> dict | (dict, str)``: the JSON
result and, optionally, a short human summary printed without ``--json``.
"""
