"""``adp dashboard``: a read-only live view of one or more run directories in the browser.

- ``state``: :class:`RunView`, what the dashboard knows about one run, refreshed incrementally
  from the run directory (metrics lines by byte offset, heartbeats, checkpoints, eval files).
- ``episodes``: listing recorded episodes and the episode viewer's payload (world, path,
  schedule).
- ``api``: the JSON API (one function per endpoint, routed by path).
- ``server``: the HTTP server (stdlib ``ThreadingHTTPServer``) serving the API and ``static/``.
- ``cli``: the ``adp dashboard`` subcommand.
- ``synthetic``: realistic synthetic run directories for the tests and the benchmark.

Nothing is imported here, so ``adp --help`` stays cheap.
"""
