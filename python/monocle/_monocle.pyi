"""monocle's native module (`monocle._monocle`, re-exported as `monocle`): monocular visual
odometry, driven frame by frame from numpy.

Poses are 4x4 camera-to-world matrices (world = the first camera, in the scale of the first
initialisation); images are uint8 arrays of shape (H, W), or (H, W, 3) RGB.
"""

from os import PathLike
from typing import Iterator, Optional, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, PathLike]

class Camera:
    """An image size, intrinsics and a lens model."""

    @staticmethod
    def pinhole(width: int, height: int, fx: float, fy: float, cx: float, cy: float) -> Camera: ...
    @staticmethod
    def radial_tangential(
        width: int, height: int, fx: float, fy: float, cx: float, cy: float,
        k1: float, k2: float, p1: float, p2: float, k3: float = 0.0,
    ) -> Camera: ...
    @staticmethod
    def kannala_brandt(
        width: int, height: int, fx: float, fy: float, cx: float, cy: float,
        k1: float, k2: float, k3: float, k4: float,
    ) -> Camera: ...
    @staticmethod
    def vamr_radial(
        width: int, height: int, fx: float, fy: float, cx: float, cy: float, k1: float, k2: float,
    ) -> Camera: ...
    @staticmethod
    def fov(width: int, height: int, fx: float, fy: float, cx: float, cy: float, omega: float) -> Camera: ...
    @staticmethod
    def from_file(path: _Path, width: Optional[int] = None, height: Optional[int] = None) -> Camera:
        """K.txt, camera.toml, OpenCV YAML / XML, Kalibr camchain.yaml, ROS camera_info YAML or
        EuRoC sensor.yaml; width and height when the file does not state the size."""
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def fx(self) -> float: ...
    @property
    def fy(self) -> float: ...
    @property
    def cx(self) -> float: ...
    @property
    def cy(self) -> float: ...
    @property
    def model(self) -> str:
        """pinhole, radial-tangential, kannala-brandt, vamr-radial or fov."""
    @property
    def distortion(self) -> dict[str, Union[str, float]]: ...
    def project(self, points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """(N, 3) camera-frame points to (N, 2) pixels; NaN where not visible."""
    def unproject(self, pixels: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """(N, 2) pixels to (N, 3) unit bearings; NaN where the model has no inverse."""

class ConfigSection:
    """One section of a Config; its keys are attributes (setting one validates the config)."""

    def __getattr__(self, name: str) -> Union[bool, int, float, str, list]: ...
    def __setattr__(self, name: str, value: Union[bool, int, float, str, list]) -> None: ...

class Config:
    """Every tunable of the pipeline, validated on every change as `monocle run --config`
    validates a file (ValueError with the same message)."""

    seed: int
    features: ConfigSection
    tracking: ConfigSection
    bootstrap: ConfigSection
    localisation: ConfigSection
    mapping: ConfigSection
    keyframes: ConfigSection
    ba: ConfigSection
    loop_closure: ConfigSection
    def __init__(self) -> None: ...
    @staticmethod
    def from_toml(path: _Path) -> Config: ...
    @staticmethod
    def from_toml_str(text: str) -> Config: ...
    def to_toml(self) -> str: ...

class Frame:
    index: int
    timestamp: str
    """As the dataset wrote it."""
    time: float
    image: npt.NDArray[np.uint8]
    """(H, W) gray."""

class DatasetIter(Iterator[Frame]):
    def __next__(self) -> Frame: ...

class Dataset:
    """A sequence of frames decoded lazily, with its camera and ground truth."""

    camera: Camera
    layout: str
    timestamps: list[str]
    has_timestamps: bool
    warnings: list[str]
    mask: Optional[npt.NDArray[np.uint8]]
    """(H, W): white pixels used, black never; None without a mask."""
    def __len__(self) -> int: ...
    def __getitem__(self, index: int) -> Frame: ...
    def __iter__(self) -> DatasetIter: ...
    def ground_truth(self) -> Optional[npt.NDArray[np.float64]]:
        """(N, 4, 4) camera-to-world poses, or None."""

def open_dataset(
    path: _Path,
    camera: Optional[_Path] = None,
    mask: Optional[_Path] = None,
    topic: Optional[str] = None,
) -> Dataset:
    """Every layout `monocle run` reads (image folder, KITTI, Malaga, EuRoC, TUM RGB-D, TUM
    mono, a video, a ROS 1 or ROS 2 bag); `camera` is a calibration file replacing the
    dataset's own camera, `mask` an image replacing its mask.png, `topic` a bag's image topic."""

class FrameResult:
    index: int
    pose: npt.NDArray[np.float64]
    """4x4 camera-to-world, as estimated at this frame."""
    status: str
    """bootstrapping, initialised, tracked or lost."""
    tracked: int
    inliers: int
    keypoints: npt.NDArray[np.float64]
    """(N, 2) pixels of the keypoints with a landmark."""
    landmarks: npt.NDArray[np.float64]
    """(N, 3) their landmarks, row for row."""
    candidates: npt.NDArray[np.float64]
    """(M, 2) pixels of the candidate tracks."""
    new_landmarks: int
    failures: list[str]
    times: dict[str, float]
    """Seconds per stage: pyramid, tracking, localisation, mapping, ba, loop_closure, total."""

class VisualOdometry:
    def __init__(
        self,
        camera: Camera,
        config: Optional[Config] = None,
        mask: Optional[npt.NDArray[np.uint8]] = None,
        map: Optional[_Path] = None,
    ) -> None:
        """`mask`: uint8 (H, W), white pixels used, black ones never yield corners or tracks.
        `map`: a saved map to start from (`save_map`); poses come out in its frame."""
    def save_map(self, path: _Path, extend: bool = False) -> int:
        """Saves the map so far into `path` (never over a file that is no map); its keyframes.
        `extend`: the map started from (`map=`), with this stream's keyframes where it had none."""
    def process(self, image: npt.NDArray[np.uint8]) -> FrameResult:
        """The next frame; releases the GIL while it is processed."""
    def trajectory(self, adjusted: bool = False) -> npt.NDArray[np.float64]:
        """(N, 4, 4) every pose so far, with the bundle-adjustment refinements and the loops
        closed so far. `adjusted`: with the global adjustment after the loops (seconds on a
        long drive; once, at the end), as `trajectory.tum` has it."""
    def map_points(self) -> npt.NDArray[np.float64]:
        """(M, 3) landmarks."""
    reinitialisations: int
    maps: int
    config: Config

def evaluate(
    estimate: npt.NDArray[np.float64],
    ground_truth: npt.NDArray[np.float64],
    align: str = "sim3",
) -> dict:
    """The figures of `monocle eval` (keys of eval.json) for matched (N, 4, 4) pose arrays;
    align is "sim3", "se3" or "none"."""

def run_folder(
    dataset: _Path,
    out: _Path,
    *,
    config: Optional[_Path] = None,
    preset: Optional[str] = None,
    seed: Optional[int] = None,
    frames: Optional[tuple[int, int]] = None,
    camera: Optional[_Path] = None,
    mask: Optional[_Path] = None,
    topic: Optional[str] = None,
    odometry: Optional[_Path] = None,
    force: bool = False,
    threads: Optional[int] = None,
    map: Optional[_Path] = None,
    save_map: Optional[_Path] = None,
    extend_map: bool = False,
) -> list[str]:
    """`monocle run DATASET --out OUT ...`: writes the same folder, byte for byte (`threads`:
    a pool of that many threads; the results are the same at any count; `save_map`, `map` and
    `extend_map`: `--save-map`, `--map` and `--extend-map`). Returns the lines the CLI prints; ValueError with its message
    when the run fails."""
