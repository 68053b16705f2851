import sys

from .commands.cli import main

sys.exit(main(prog="python -m codegen"))
