"""monocle: monocular visual odometry, driven frame by frame from numpy (the native module,
`monocle._monocle`, re-exported here), and `monocle.batch`: many sequences x configs x seeds,
on Dask or a local process pool."""

from ._monocle import *  # noqa: F401,F403
from ._monocle import __version__  # noqa: F401
