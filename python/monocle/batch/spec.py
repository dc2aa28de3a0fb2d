"""What a batch runs: the sequences (paths or globs), the config variants (files, the defaults,
and a sweep of keys over them) and the seeds, from arguments or a TOML spec."""

from __future__ import annotations

import glob
import hashlib
import itertools
import os
import pathlib
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Optional, Sequence, Union

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - older Pythons install tomli with [batch]
    import tomli as tomllib  # type: ignore[no-redef]

from .. import _monocle

PathLike = Union[str, "os.PathLike[str]"]


@dataclass(frozen=True)
class ConfigVariant:
    """One pipeline config of a batch: its label, its full TOML text (every key, as
    `monocle.Config.to_toml` writes it) and the hash of that text."""

    name: str
    toml: str
    hash: str = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "hash", hashlib.sha256(self.toml.encode()).hexdigest()[:12])


@dataclass(frozen=True)
class Spec:
    """Sequences x configs x seeds: every combination is one job."""

    sequences: tuple
    configs: tuple
    seeds: tuple


def expand_sequences(patterns: Iterable[PathLike], base: pathlib.Path) -> list[pathlib.Path]:
    """Each pattern as a path (relative ones from `base`); a pattern with glob characters is
    every match, sorted. A glob that matches nothing is an error naming it; a plain path is
    kept as given (a missing one fails as its own job, with the run's message)."""
    out: list[pathlib.Path] = []
    for pattern in patterns:
        text = os.fspath(pattern)
        path = pathlib.Path(text).expanduser()
        if not path.is_absolute():
            path = base / path
        if glob.has_magic(text):
            matches = sorted(pathlib.Path(m) for m in glob.glob(str(path)))
            if not matches:
                raise ValueError(f"sequence pattern {text!r} matches nothing (from {base})")
            out.extend(matches)
        else:
            out.append(path)
    unique: list[pathlib.Path] = []
    for p in out:
        p = p.resolve()
        if p not in unique:
            unique.append(p)
    if not unique:
        raise ValueError("a batch needs at least one sequence")
    return unique


def _base_config(entry: Union[PathLike, "_monocle.Config"], base: pathlib.Path):
    """A config entry as (label, Config): "default", a TOML file, or a Config."""
    if isinstance(entry, _monocle.Config):
        return "config", _monocle.Config.from_toml_str(entry.to_toml())
    text = os.fspath(entry)
    if text == "default":
        return "default", _monocle.Config()
    path = pathlib.Path(text).expanduser()
    if not path.is_absolute():
        path = base / path
    try:
        return path.stem, _monocle.Config.from_toml(path)
    except ValueError as e:
        raise ValueError(f"config {text}: {e}") from None


def _set_key(config, key: str, value: Any) -> None:
    """Sets `section.key` on `config` (validated as a config file would be)."""
    if key == "seed":
        raise ValueError("sweep key `seed`: give the seeds as `seeds`")
    section, dot, name = key.partition(".")
    if not dot or not name or "." in name:
        raise ValueError(f"sweep key {key!r}: expected `section.key`, such as `tracking.window`")
    try:
        setattr(getattr(config, section), name, value)
    except AttributeError:
        raise ValueError(f"sweep key {key!r}: no such config key") from None
    except ValueError as e:
        raise ValueError(f"sweep key {key!r} = {value!r}: {e}") from None


def config_variants(
    configs: Optional[Sequence[Union[PathLike, "_monocle.Config"]]],
    sweep: Optional[Mapping[str, Sequence[Any]]],
    base: pathlib.Path,
) -> list[ConfigVariant]:
    """Every config (the defaults when none) under every combination of the sweep's values
    (`{"tracking.window": [15, 21, 31]}`), as full TOML texts; duplicates collapse."""
    sweep = dict(sweep or {})
    for key, values in sweep.items():
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
            raise ValueError(f"sweep key {key!r}: expected a non-empty list of values")
    keys = list(sweep)
    variants: list[ConfigVariant] = []
    for entry in configs or ["default"]:
        label, config = _base_config(entry, base)
        for combo in itertools.product(*(sweep[k] for k in keys)):
            c = _monocle.Config.from_toml_str(config.to_toml())
            for key, value in zip(keys, combo):
                _set_key(c, key, value)
            name = label
            if keys:
                name += " " + " ".join(f"{k}={v}" for k, v in zip(keys, combo))
            v = ConfigVariant(name, c.to_toml())
            if all(v.hash != w.hash for w in variants):
                variants.append(v)
    return variants


def make_spec(sequences, configs=None, seeds=(0,), sweep=None, base=None) -> Spec:
    """The spec of `monocle.batch.run`'s arguments (relative paths from `base`, default the
    current folder)."""
    base = pathlib.Path(base or os.getcwd())
    if isinstance(sequences, (str, os.PathLike)):
        sequences = [sequences]
    seeds = tuple(seeds)
    if not seeds or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds):
        raise ValueError(f"seeds must be non-negative integers, got {list(seeds)!r}")
    return Spec(
        sequences=tuple(expand_sequences(sequences, base)),
        configs=tuple(config_variants(configs, sweep, base)),
        seeds=tuple(dict.fromkeys(seeds)),
    )


SPEC_KEYS = {"sequences", "configs", "seeds", "sweep"}


def load_spec(path: PathLike) -> Spec:
    """A TOML spec: `sequences` (paths or globs, relative to the spec's folder), `configs`
    (files, or "default"), `seeds` (a list), and a `[sweep]` table of `"section.key" = [values]`.
    Errors name the file and the key."""
    path = pathlib.Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as e:
        raise ValueError(f"{path}: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: {e}") from None
    unknown = sorted(set(data) - SPEC_KEYS)
    if unknown:
        raise ValueError(f"{path}: unknown key `{unknown[0]}` (expected {', '.join(sorted(SPEC_KEYS))})")
    if "sequences" not in data:
        raise ValueError(f"{path}: missing key `sequences`")
    for key, kind in (("sequences", list), ("configs", list), ("seeds", list), ("sweep", dict)):
        if key in data and not isinstance(data[key], kind):
            raise ValueError(f"{path}: key `{key}` must be a {'table' if kind is dict else 'list'}")
    try:
        return make_spec(
            data["sequences"],
            data.get("configs"),
            data.get("seeds", [0]),
            data.get("sweep"),
            base=path.resolve().parent,
        )
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
