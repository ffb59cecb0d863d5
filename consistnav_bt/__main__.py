"""``python -m consistnav_bt`` is the ``consistnav-bt`` command."""

from consistnav_bt.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
