"""``python -m gcs_tools.commands COMMAND ...``: the MAVLink commands on their own (the same
sub-parsers ``sitl-gcs`` hooks in), e.g. for tests and before ``gcs_tools.cli`` registers them."""
import argparse
import sys

from gcs_tools.commands import register


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="sitl-gcs", description="Ground-station tools of difftraj-sitl (MAVLink).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    register(sub)
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_usage(sys.stderr)
        print("sitl-gcs: error: a COMMAND is required", file=sys.stderr)
        return 2
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
