"""Learned policies as plain weights: a multilayer perceptron over the flat observation, stored
in a ``.npz`` file (no pickle) and run by a NumPy forward pass, so playing one needs no torch.

The network maps the flat observation ``x`` (the fields in sorted key order, as
``obs_mode="flat"`` and ``gymnasium.spaces.flatten`` lay them out) to the logits of the
``Discrete(18)`` actions:

    h_0 = x,  h_k = f(W_k h_{k-1} + b_k) (k = 1 .. L - 1),  logits = W_L h_{L-1} + b_L,

with ``f`` = tanh or ReLU. Invalid actions (``info["action_mask"]``) get logit ``-inf``; the
deterministic policy takes the argmax, the stochastic one samples the softmax.

The file holds ``w0, b0, .., w{L}, b{L}`` and ``meta``, a JSON text with the activation, the
observation keys and length, what every input slot means (``observation``:
:func:`hig_env.observer.observation_meaning`; a player refuses an env where a slot means
another thing, naming it), and the provenance: the env id and arguments it was trained with,
the command, seed, data and commit that made it. The packaged policies
(:func:`packaged_policies`) are in ``hig_env/weights/``.
"""

from __future__ import annotations

import json
import os
import struct
import tempfile
import zipfile
import zlib
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from .errors import FileAccessError, InvalidArgumentError, ModelFileError, short_repr
from .observer import OwnObservation, meaning_difference
from .policies import Policy

__all__ = ["MLPPolicy", "MLPWeights", "load_weights", "packaged_policies", "save_weights"]

_ACTIVATIONS = ("tanh", "relu")
FORMAT = 1


class MLPWeights:
    """The layers ``[(W_k, b_k)]`` (``W_k`` of shape ``(out, in)``) and the metadata."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], meta: dict[str, Any]) -> None:
        if not layers:
            raise InvalidArgumentError("an MLP needs at least one layer")
        act = meta.get("activation")
        if act not in _ACTIVATIONS:
            raise InvalidArgumentError(f"activation must be one of {_ACTIVATIONS}, got {act!r}")
        for k, (w, b) in enumerate(layers):
            if w.ndim != 2 or b.shape != (w.shape[0],):
                raise InvalidArgumentError(
                    f"layer {k}: weight {w.shape} and bias {b.shape} do not fit"
                )
            if k and w.shape[1] != layers[k - 1][0].shape[0]:
                raise InvalidArgumentError(
                    f"layer {k} takes {w.shape[1]} inputs, layer {k - 1} gives "
                    f"{layers[k - 1][0].shape[0]}"
                )
            if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
                raise InvalidArgumentError(f"layer {k} has a non-finite weight")
        self.layers = [(np.asarray(w, np.float64), np.asarray(b, np.float64)) for w, b in layers]
        self.meta = dict(meta)
        self.activation = act

    @property
    def obs_len(self) -> int:
        return int(self.layers[0][0].shape[1])

    @property
    def n_actions(self) -> int:
        return int(self.layers[-1][0].shape[0])

    def masked_logits(self, x: npt.ArrayLike, mask: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The logits of one flat observation, ``-inf`` where ``mask`` is False."""
        return np.where(np.asarray(mask, dtype=bool), self.logits(x), -np.inf)

    def greedy(self, x: npt.ArrayLike, mask: npt.ArrayLike) -> int:
        """The deterministic policy's action: the argmax of :meth:`masked_logits`."""
        return int(np.argmax(self.masked_logits(x, mask)))

    def logits(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The logits of a flat observation (or a batch of them, one per row)."""
        h = np.asarray(x, dtype=np.float64)
        f = np.tanh if self.activation == "tanh" else (lambda v: np.maximum(v, 0.0))
        for k, (w, b) in enumerate(self.layers):
            h = h @ w.T + b
            if k < len(self.layers) - 1:
                h = f(h)
        return h


def save_weights(path: str | os.PathLike[str], weights: MLPWeights) -> Path:
    """Write ``weights`` to ``path`` (a ``.npz``; an existing file is refused, also one that
    appears while this writes). The file is written under a temporary name and linked into
    place, so a failed write leaves no partial file; an ``OSError`` is a
    :class:`~hig_env.errors.FileAccessError` naming the path."""
    p = Path(path)
    if p.suffix != ".npz":
        raise InvalidArgumentError(f"weights go to a .npz file, got {os.fspath(path)!r}")
    if os.path.lexists(p):
        raise InvalidArgumentError(f"{os.fspath(p)!r} exists; remove it or pick another name")
    arrays: dict[str, Any] = {}
    for k, (w, b) in enumerate(weights.layers):
        arrays[f"w{k}"] = w.astype(np.float32)
        arrays[f"b{k}"] = b.astype(np.float32)
    meta = {**weights.meta, "format": FORMAT, "activation": weights.activation}
    try:
        arrays["meta"] = np.array(json.dumps(meta, sort_keys=True, allow_nan=False))
    except (TypeError, ValueError) as e:
        raise InvalidArgumentError(f"the weights' metadata is not plain JSON: {e}") from None
    tmp: str | None = None
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".part", dir=p.parent)
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
        os.link(tmp, p)  # fails, never replaces, when p appeared meanwhile
    except FileExistsError:
        raise InvalidArgumentError(
            f"{os.fspath(p)!r} exists; remove it or pick another name"
        ) from None
    except OSError as e:
        raise FileAccessError(f"cannot write {os.fspath(p)!r}: {e.strerror or e}") from None
    finally:
        if tmp is not None and os.path.lexists(tmp):
            os.unlink(tmp)
    return p


#: The largest total (uncompressed) size of the arrays of a weights file read.
MAX_WEIGHTS_BYTES = 256 << 20

#: What reading a damaged archive raises: zip, zlib and ``.npy`` header errors, a truncated
#: member, text that is not JSON, an encrypted or oddly compressed member.
_READ_ERRORS = (
    OSError,
    EOFError,
    ValueError,
    KeyError,
    TypeError,
    IndexError,
    OverflowError,
    NotImplementedError,
    RuntimeError,  # with RecursionError: JSON nested too deeply, an encrypted member
    zipfile.BadZipFile,
    zlib.error,
    struct.error,
)


def load_weights(path: str | os.PathLike[str]) -> MLPWeights:
    """Read a ``.npz`` written by :func:`save_weights` (no pickle is loaded). A path that is
    missing is an :class:`~hig_env.errors.InvalidArgumentError`, a folder or FIFO a
    :class:`~hig_env.errors.FileAccessError`; a file that is not such weights (empty,
    truncated, damaged, arrays larger than :data:`MAX_WEIGHTS_BYTES`, metadata that is not a
    JSON object, layers that do not fit) a :class:`~hig_env.errors.ModelFileError` naming the
    file and the problem in one line."""
    from .readers import regular_file

    p = regular_file(path, "weights file")
    name = repr(os.fspath(p))
    try:
        layers, meta = _read_weights(p, name)
    except ModelFileError:
        raise
    except RecursionError:
        raise ModelFileError(f"{name}: its metadata is nested too deeply") from None
    except MemoryError:
        raise ModelFileError(f"{name}: too large to read") from None
    except _READ_ERRORS as e:
        detail = short_repr(str(e), 200).strip("'\"")
        raise ModelFileError(
            f"{name} is not an MLP weights file ({type(e).__name__}: {detail})"
        ) from None
    if meta.get("format") != FORMAT:
        raise ModelFileError(
            f"{name} has format {short_repr(meta.get('format'))}, this version reads {FORMAT}"
        )
    try:
        return MLPWeights(layers, meta)
    except InvalidArgumentError as e:
        raise ModelFileError(f"{name}: {e}") from None


def _read_weights(p: Path, name: str) -> tuple[list[tuple[np.ndarray, np.ndarray]], dict[str, Any]]:
    """The layers and metadata of the weights file ``p`` (``name`` is its repr); see
    :func:`load_weights`."""
    with open(p, "rb") as f:
        head = f.read(4)
        if not head:
            raise ModelFileError(f"{name} is not an MLP weights file: it is empty")
        if head != b"PK\x03\x04":
            raise ModelFileError(f"{name} is not an MLP weights file: not a .npz (zip) archive")
        f.seek(0)
        return _read_npz(f, name)


def _read_npz(f: Any, name: str) -> tuple[list[tuple[np.ndarray, np.ndarray]], dict[str, Any]]:
    """The layers and metadata of the open ``.npz`` file ``f``."""
    with np.load(f, allow_pickle=False) as z:
        total = sum(i.file_size for i in z.zip.infolist())
        if total > MAX_WEIGHTS_BYTES:
            raise ModelFileError(
                f"{name}: its arrays take {total} bytes, more than {MAX_WEIGHTS_BYTES}"
            )
        if "meta" not in z.files:
            raise ModelFileError(f"{name} has no 'meta' entry")
        raw = z["meta"]
        if raw.shape != () or raw.dtype.kind != "U":
            raise ModelFileError(f"{name}: 'meta' must be one string, got {short_repr(raw)}")
        meta = json.loads(str(raw))
        if not isinstance(meta, dict):
            raise ModelFileError(f"{name}: 'meta' must be a JSON object, got {type(meta).__name__}")
        n = sum(1 for k in z.files if k.startswith("w"))
        layers = []
        for k in range(n):
            if f"w{k}" not in z.files or f"b{k}" not in z.files:
                raise ModelFileError(f"{name}: layer {k} lacks w{k} or b{k}")
            w, b = z[f"w{k}"], z[f"b{k}"]
            for key, a in ((f"w{k}", w), (f"b{k}", b)):
                if a.dtype.kind not in "fiu":
                    raise ModelFileError(f"{name}: {key} holds {a.dtype}, not numbers")
            layers.append((w, b))
    return layers, meta


def packaged_policies() -> dict[str, Path]:
    """The learned policies shipped with the package: ``{name: path}``, the name being the
    file's stem (e.g. ``"dagger-atc"``)."""
    root = resources.files("hig_env") / "weights"
    out = {}
    if root.is_dir():
        for entry in sorted(root.iterdir(), key=lambda e: e.name):
            if entry.name.endswith(".npz"):
                out[entry.name.removesuffix(".npz")] = Path(str(entry))
    return out


class MLPPolicy(Policy):
    """An :class:`MLPWeights` network acting in a tracking env (Discrete actions).

    The network reads the observation it was trained on: when the env's observation settings
    differ from the training ones (``meta["env_kwargs"]``), it observes through an
    :class:`hig_env.observer.Observer` (:class:`hig_env.observer.OwnObservation`); episode
    settings that differ are refused.
    ``deterministic=False`` samples the masked softmax with a generator seeded at every
    :meth:`reset` from ``(seed, the episode seed)``.
    """

    def __init__(
        self,
        env: gym.Env,
        weights: MLPWeights | str | os.PathLike[str],
        deterministic: bool = True,
        seed: int = 0,
        name: str = "mlp",
    ) -> None:
        super().__init__(env)
        if not isinstance(weights, MLPWeights):
            weights = load_weights(weights)
        if not self.discrete:
            raise InvalidArgumentError("MLP policies act in discrete action mode only")
        self.weights = weights
        trained = dict(weights.meta.get("env_kwargs") or {})
        self.own = OwnObservation(env, trained, f"policy {name!r}")
        self.reads_observation = self.own.reads_env_observation
        space = self.own.space(env)
        self.flatten = space if isinstance(space, gym.spaces.Dict) else None
        meaning = weights.meta.get("observation")
        if isinstance(meaning, dict):
            why = meaning_difference(meaning, self.own.observer.twin if self.own.observer else env)
            if why is not None:
                raise InvalidArgumentError(
                    f"policy {name!r} reads an observation that means something else here: {why}"
                )
        n = int(gym.spaces.flatdim(space))
        if n != weights.obs_len:
            raise InvalidArgumentError(
                f"policy {name!r} takes observations of length {weights.obs_len}, the env gives {n}"
            )
        if weights.n_actions != int(getattr(env.action_space, "n", -1)):
            raise InvalidArgumentError(
                f"policy {name!r} gives {weights.n_actions} action logits, the env has "
                f"{getattr(env.action_space, 'n', env.action_space)} actions"
            )
        self.deterministic, self.seed = bool(deterministic), int(seed)
        self._rng = np.random.default_rng(self.seed)

    def reset(self) -> None:
        self.own.reset()
        ss = np.random.SeedSequence([self.seed, int(self.core.episode_seed)])
        self._rng = np.random.default_rng(ss)

    def act(self, obs: Any, info: dict[str, Any]) -> Any:
        obs = self.own(obs)
        x: Any = gym.spaces.flatten(self.flatten, obs) if self.flatten is not None else obs
        mask = info.get("action_mask", np.ones(self.weights.n_actions, bool))
        if self.deterministic:
            a = self.weights.greedy(x, mask)
        else:
            z = self.weights.masked_logits(x, mask)
            p = np.exp(z - z.max())
            a = int(self._rng.choice(z.size, p=p / p.sum()))
        return self.own.record(np.int64(a))
