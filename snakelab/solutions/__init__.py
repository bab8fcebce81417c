"""Worked solutions of the chapters' exercises, one module per chapter (``chapter00`` ... ``chapter09``).

One job: answer each exercise with code that runs. ``chapterNN.exercise_K()`` runs the
experiment exercise K of chapter NN asks for and returns its numbers (a dict); its
docstring says what to expect and why. The chapters only state the exercises, so a
reader predicts before looking; ``tests/test_solutions.py`` runs every solution and checks
the property it explains. Sizes are small, so each runs in seconds.

Examples
--------
>>> from snakelab.solutions import chapter01
>>> sorted(chapter01.exercise_1())
['bend_deg', 'euler_deg']
"""

__all__ = ["CHAPTERS"]

CHAPTERS = ("chapter00", "chapter01", "chapter02", "chapter02b", "chapter03", "chapter04", "chapter05",
            "chapter06", "chapter07", "chapter08", "chapter09", "chapter10")
"""The solution modules, one per chapter (``snakelab.solutions.<name>``)."""
