"""Subcommands of the ``knowno`` CLI, one module each (see ``knowno_drake.cli``)."""
