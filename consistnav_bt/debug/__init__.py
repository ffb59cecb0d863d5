"""Debugging a run: tick snapshots and their replay (see ``docs/snapshots.md``).

``recorder``    :class:`~consistnav_bt.debug.recorder.SnapshotRecorder`, one gzip JSON Lines file per episode
``reader``      :func:`~consistnav_bt.debug.reader.read_snapshot`, tolerant of damaged files
``summary``     how a blackboard value becomes a small JSON summary
``format``      the format's name, version, status codes and tree structure
``frames``      the frames level (version 2): camera frames, map deltas, every frontier and candidate
``expressions`` the ``--when`` condition language
``replay``      the views ``consistnav-bt replay`` prints
``cli``         the ``replay`` subcommand
"""
