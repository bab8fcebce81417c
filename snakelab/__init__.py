"""snakelab: learning-based configuration estimation of a multi-segment continuum robot.

A research workbook reproducing Reiter et al., BioRob 2012, on synthetic stereo views.
One module per stage of the data flow (see the README): ``kinematics``, ``robot``,
``camera``, ``render``, ``dataset``, ``physics``, ``segmentation``, ``descriptors``,
``features``, ``estimation``, ``metrics``, ``pipeline``, ``experiments``; ``cache`` and
``reproduce`` support them, ``style`` and ``plotting`` draw the figures. The chapters' own
tools (the notebook map, their checks, the exercise solutions) are not part of the library:
they live beside the chapters, in ``notebooks/workbook``.
Importing the package has no side effects; import the stage you need.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
