"""Worked solutions of the chapters' exercises, one module per chapter (``chapter00`` ... ``chapter11``).

One job: answer each exercise with code that runs. ``chapterNN.exercise_K()`` runs the
experiment exercise K of chapter NN asks for and returns its numbers (a dict); its
docstring says what to expect and why. The chapters only state the exercises, so a
reader predicts before looking; ``tests/test_solutions.py`` runs every solution and checks
the property it explains. Sizes are small, so each runs in seconds. A chapter's module is
imported on first use, so ``solutions.chapter01.exercise_1()`` works after
``from workbook import solutions`` and loads only what that chapter needs.

Examples
--------
>>> from workbook import solutions
>>> sorted(solutions.chapter01.exercise_1())
['bend_deg', 'euler_deg']
"""

import importlib

__all__ = ["CHAPTERS"]

CHAPTERS = ("chapter00", "chapter01", "chapter02", "chapter02b", "chapter03", "chapter04", "chapter05",
            "chapter06", "chapter07", "chapter08", "chapter09", "chapter10", "chapter11")
"""The solution modules, one per chapter (``workbook.solutions.<name>``)."""


def __getattr__(name):
    if name in CHAPTERS:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
