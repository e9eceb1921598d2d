"""Command lines of the rig's Python programs (argparse)."""
import argparse
import sys


class Parser(argparse.ArgumentParser):
    """argparse with the project's error form: one line "NAME: message (see --help)" on
    stderr and exit status 2 (NAME: the program's short name, e.g. fault-campaign)."""

    def __init__(self, name, **kw):
        kw.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(**kw)
        self.short_name = name

    def error(self, message):
        print(f"{self.short_name}: {message} (see --help)", file=sys.stderr)
        sys.exit(2)
