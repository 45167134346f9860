"""``pile-drake report``: the paper's tables and figures, and what it did not measure,
regenerated from scratch into ``docs/results.md`` (:func:`build.build_report`)."""
