"""Helpers shared by the command-line tests."""

import argparse


def leaf_parsers(parser, path=()):
    """(command path, parser) of every leaf subcommand below ``parser``."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from leaf_parsers(sub, (*path, name))
            return
    yield path, parser
