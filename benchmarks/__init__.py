"""devlearn's benchmark suite: the scripts behind ``benchmarks/results/`` and the helpers they share
(``_report``, ``_gaits``), importable as ``benchmarks.<name>`` from the repository root.

Every script runs either way from the repository root, with the same imports (this checkout's
``benchmarks`` and ``devlearn``)::

    python benchmarks/fig7_table.py CAMPAIGN_DIR --out DIR
    python -m benchmarks.fig7_table CAMPAIGN_DIR --out DIR

``benchmarks/README.md`` is the index: what each script and campaign file measures, its cost, its
command and the page it writes.
"""
