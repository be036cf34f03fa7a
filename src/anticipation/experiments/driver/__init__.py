"""The driver above the experiments: what runs them and writes their outputs.

- ``reproduce``: the run loop and its entry points (:func:`~.reproduce.reproduce`,
  :func:`~.reproduce.discover`); ``selection``: the ``only`` selectors and the report order;
  ``runner``: one experiment, reused or run, its result checked; ``result_cache`` and
  ``fingerprint``: stored results and the code hash that keys them; ``outputs``: the
  ``results.json`` document, the machine, and the order the files are written in.
- ``report``: ``report.html`` and ``report.md`` (``report_format`` with ``report_cells`` and
  ``report_run``, ``report_targets``, ``report_html`` with ``report_html_entry`` and
  ``report_html_markup``, ``report_markdown``).
- ``schema``: the format of ``results.json`` (``json_schema``: the validator it is checked with).
"""
