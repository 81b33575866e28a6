"""Evaluation: run records, results files, the paper's aggregation protocol and its tables.

- ``score``: the BARN score of one run (the one definition).
- ``records``: :class:`RunRecord` (one JSON line per run), :class:`RunKey`, errors.
- ``results_file``: resumable JSONL appender, reader, keys of recorded runs.
- ``protocol``: per-world trimming (drop n//4 best and worst), 50 s for failures, averages.
- ``tables``: Tables I-III as Markdown, LaTeX (booktabs) or CSV; ``cli``: ``adp export``.
- ``method_names``: the paper's method names in table order.

Nothing is imported here, so importing one submodule stays cheap.
"""
