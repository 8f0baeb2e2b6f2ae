"""``python -m segflow``: the ``segflow`` command."""

from segflow.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
