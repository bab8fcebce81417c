"""Draw the README's picture: one rendered stereo pair with its K-means masks and Sobel edges.

Run from the repository root: ``.venv/bin/python data/make_readme_figure.py`` (writes
``data/readme-stereo-pair.png``).
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from snakelab import experiments, features  # noqa: E402
from snakelab.plotting import segmentation as sfig  # noqa: E402
from snakelab.style import use_style  # noqa: E402

use_style()
ds = experiments.benchmark_dataset(n_frames=8, progress=False)
frame = ds.frame(3)
seg = features.fit_segmenter(ds)
labels = seg.predict(frame.left)
fig, axes = plt.subplots(1, 3, figsize=(11, 3.1))
sfig.show_image(axes[0], frame.left, "left camera")
sfig.show_image(axes[1], frame.right, "right camera")
sfig.show_labels(axes[2], labels, seg, title="K-means segments (left)",
                 crop=sfig.bbox_crop(labels > 0, 30, square=True))
for ax in axes:
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_xlabel("")
    ax.set_ylabel("")
fig.tight_layout()
out = Path(__file__).with_name("readme-stereo-pair.png")
fig.savefig(out, dpi=72)
print(f"wrote {out}")
