"""The snapshot viewer: a tick snapshot as one self-contained HTML page (``docs/viewer.md``).

``page``     the page's data (the header and the tick records) and the HTML around it
``index``    the index page of a run folder (one row per episode, sortable)
``cli``      the ``view`` subcommand
``static/``  the page's script and style, inlined into every page, so a page needs no
             network and opens from ``file://``: ``viewer.js`` (the data model, the frame, the
             timeline, the keys), ``panels.js`` (tree, blackboard, candidates, node details),
             ``map.js`` (map, camera), ``viewer.css``; ``index.js``/``index.css`` for a run's index
"""
