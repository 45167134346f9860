"""The report's studies, one module each, every one a :class:`~pile_drake.report.study.Study`
(``STUDY``): a ``run(context)`` that returns its numbers and a ``render(numbers, cfg)``
that writes its text. :data:`STUDIES` is the order a report runs them in (and the order
of their numbers in ``results.json``); :data:`PAGE` the order of their text in
``results.md``."""

from __future__ import annotations

from ..study import Study
from . import (
    adaptation,
    arm,
    compute,
    data,
    generalisation,
    kernels,
    loops,
    lstsq,
    models,
    planning,
    prediction,
    ranking,
    refit,
    targets,
    transfer,
)

#: every study, in the order a report runs them: the datasets and fits the others use first,
#: then the trained models (if any) in effect for every study after; the long closed-loop
#: studies that keep their runs last
STUDIES: tuple[Study, ...] = tuple(
    m.STUDY
    for m in (
        data,
        lstsq,
        refit,
        models,
        prediction,
        kernels,
        loops,
        targets,
        compute,
        arm,
        generalisation,
        ranking,
        transfer,
        planning,
        adaptation,
    )
)

#: the page's order: the least-squares comparison runs right after the datasets (so the
#: run's timings and results.json keep the order they always had) but reads after the
#: paper's Table 1; the models line belongs to the Data section. Every study with text is
#: here (tests/test_report.py checks)
PAGE: tuple[Study, ...] = tuple(
    m.STUDY
    for m in (
        data,
        models,
        prediction,
        lstsq,
        kernels,
        loops,
        targets,
        compute,
        arm,
        generalisation,
        ranking,
        transfer,
        planning,
        adaptation,
    )
)

#: the studies by their key (``results.json``'s and ``--section``'s name)
BY_KEY: dict[str, Study] = {s.key: s for s in STUDIES if s.key}
