"""``python -m ehbench``: the same command line as the ``ehbench`` script (ehbench.cli)."""

from ehbench.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
