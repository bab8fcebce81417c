"""Figure helpers, one module per chapter, so notebook cells show the figure, not the plumbing.

Each function draws on a given matplotlib ``Axes`` (or creates a figure), labels its
axes with units, and returns what it drew. Nothing here runs on import.
"""

__all__ = ["beyond", "descriptors", "estimation", "experiments", "images", "kinematics", "physics", "refinement",
           "robustness", "segmentation", "stereo", "tracking"]
