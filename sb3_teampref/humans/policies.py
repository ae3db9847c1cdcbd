"""Human policies: the simulated human of a team.

A human policy is any callable ``policy(obs) -> human_action`` that maps one base-env
observation to the human's part of the joint action. The paper's oracle human (appendix C.4)
is a full-body SAC expert's deterministic action restricted to the human's dimensions; it is
shipped as a small numpy actor (:class:`MLPActorHuman`) because it runs once per env step.
"""

from __future__ import annotations

import difflib
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "ORACLE_DIR",
    "CallableHuman",
    "HumanPolicy",
    "HumanPolicySpec",
    "MLPActorHuman",
    "SB3PolicyHuman",
    "check_human_policy_spec",
    "export_sac_actor",
    "make_human_policy",
    "oracle_path",
    "oracle_provenance",
    "scripted_humans",
]

#: The shipped human oracles: ``<name>.npz`` (the actor) and ``<name>.json`` (its provenance).
ORACLE_DIR = Path(__file__).parent / "oracles"

HumanPolicy = Callable[[np.ndarray], np.ndarray]
#: What users may pass as a human policy: a shipped oracle name, an ``.npz`` actor, an SB3
#: model ``.zip``, or any callable from observation to human action.
HumanPolicySpec = str | Path | HumanPolicy


def scripted_humans() -> dict[str, HumanPolicy]:
    """The shipped scripted humans by name (the MA Highway drivers), imported on first use."""
    from sb3_teampref.humans.drivers import DRIVERS

    return dict(DRIVERS)


def oracle_path(name: str) -> Path:
    """Path of a shipped oracle actor, e.g. ``oracle_path("halfcheetah_seed0")``."""
    path = ORACLE_DIR / f"{name}.npz"
    if not path.exists():
        shipped = sorted(p.stem for p in ORACLE_DIR.glob("*.npz"))
        close = difflib.get_close_matches(name, [*shipped, *scripted_humans()], n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise FileNotFoundError(
            f"No shipped oracle named {name!r}{hint} (shipped oracles: {shipped}, scripted humans: {sorted(scripted_humans())})"
        )
    return path


def oracle_provenance(name: str) -> dict[str, Any]:
    """The provenance record (command, seed, steps, evaluation return) of a shipped oracle."""
    return json.loads((ORACLE_DIR / f"{name}.json").read_text())


def export_sac_actor(model: Any, path: str | Path, obs_normalizer: Any = None) -> None:
    """Export the deterministic actor of an SB3 ``SAC`` model as a numpy ``.npz``.

    Only the MLP weights of ``latent_pi`` and ``mu`` and the action bounds are kept
    (a few hundred kB), so inference needs neither torch nor the critic.

    :param model: a trained SB3 SAC model with an ``MlpPolicy``.
    :param path: destination ``.npz`` file.
    :param obs_normalizer: the SB3 ``VecNormalize`` the model was trained behind (its
        observation statistics, ``epsilon`` and ``clip_obs`` are kept, so the exported actor
        takes raw observations), or ``None``.
    """
    actor = model.policy.actor
    linears = [m for m in actor.latent_pi if hasattr(m, "weight")] + [actor.mu]
    arrays: dict[str, np.ndarray] = {}
    for i, layer in enumerate(linears):
        arrays[f"W{i}"] = layer.weight.detach().cpu().numpy().astype(np.float32)
        arrays[f"b{i}"] = layer.bias.detach().cpu().numpy().astype(np.float32)
    arrays["low"] = model.action_space.low.astype(np.float32)
    arrays["high"] = model.action_space.high.astype(np.float32)
    if obs_normalizer is not None and getattr(obs_normalizer, "norm_obs", False):
        rms = obs_normalizer.obs_rms
        arrays["obs_mean"] = np.asarray(rms.mean, dtype=np.float64)
        arrays["obs_std"] = np.sqrt(np.asarray(rms.var, dtype=np.float64) + obs_normalizer.epsilon)
        arrays["obs_clip"] = np.asarray(obs_normalizer.clip_obs, dtype=np.float64)
    np.savez(path, **arrays)


class MLPActorHuman:
    """Deterministic SAC actor in numpy, restricted to some action dimensions.

    Computes ``tanh(mu(relu(...relu(W0 obs))))``, rescaled to the action bounds, exactly as
    SB3's ``SAC.predict(obs, deterministic=True)`` does for an ``MlpPolicy``. An actor trained
    behind ``VecNormalize`` first normalises the observation as it did (the ``obs_mean``,
    ``obs_std`` and ``obs_clip`` of the file).

    :param path: ``.npz`` written by :func:`export_sac_actor`.
    :param dims: indices of the joint action to return (``None``: all of them).
    """

    def __init__(self, path: str | Path, dims: Sequence[int] | None = None):
        self.path = Path(path)
        data = np.load(self.path)
        n_layers = sum(1 for k in data.files if k.startswith("W"))
        self.weights = [(data[f"W{i}"].T.copy(), data[f"b{i}"]) for i in range(n_layers)]
        self.low, self.high = data["low"], data["high"]
        self.obs_normalization = (
            (data["obs_mean"], data["obs_std"], float(data["obs_clip"])) if "obs_mean" in data.files else None
        )
        self.obs_dim = self.weights[0][0].shape[0]
        self.action_dim = self.weights[-1][0].shape[1]
        self.dims = np.arange(self.action_dim) if dims is None else np.asarray(dims, dtype=np.int64)

    def full_action(self, obs: np.ndarray) -> np.ndarray:
        """The expert's full-body deterministic action for one observation or a batch."""
        x = np.asarray(obs, dtype=np.float32)
        if self.obs_normalization is not None:
            mean, std, clip = self.obs_normalization
            x = np.clip((x - mean) / std, -clip, clip).astype(np.float32)  # VecNormalize.normalize_obs
        for W, b in self.weights[:-1]:
            x = np.maximum(x @ W + b, 0.0)
        W, b = self.weights[-1]
        squashed = np.tanh(x @ W + b)
        return self.low + 0.5 * (squashed + 1.0) * (self.high - self.low)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.full_action(obs)[..., self.dims]

    def __repr__(self) -> str:
        return f"MLPActorHuman({self.path.name!r}, dims={self.dims.tolist()})"


class SB3PolicyHuman:
    """Any saved SB3 model (SAC, TD3, PPO, sb3-contrib, ...) used as a human.

    Only the policy is rebuilt from the ``.zip`` (its class, spaces, ``policy_kwargs`` and
    weights), so no algorithm class is needed; actions come from the policy's deterministic
    ``predict``, in env units.

    :param path: a model ``.zip`` saved by ``model.save()``.
    :param dims: indices to keep when the model acts on the whole joint action; ignored
        when its action space already has the human's size.
    :param human_dim: size of the human's sub-action.
    """

    def __init__(self, path: str | Path, dims: Sequence[int], human_dim: int):
        from stable_baselines3.common.save_util import load_from_zip_file

        data, params, _ = load_from_zip_file(path, device="cpu")
        if data is None or params is None or "policy" not in params:
            raise ValueError(f"{str(path)!r} is not an SB3 model saved with model.save()")
        self.policy = data["policy_class"](
            data["observation_space"], data["action_space"], lambda _: 0.0, **data.get("policy_kwargs", {})
        )
        self.policy.load_state_dict(params["policy"])
        self.policy.set_training_mode(False)
        self.path = Path(path)
        n_out = int(np.prod(data["action_space"].shape))
        self.obs_dim = int(np.prod(data["observation_space"].shape))
        self.dims = None if n_out == human_dim else np.asarray(dims, dtype=np.int64)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self.policy.predict(obs, deterministic=True)
        return action if self.dims is None else action[..., self.dims]

    def __repr__(self) -> str:
        return f"SB3PolicyHuman({self.path.name!r})"


class CallableHuman:
    """Wrap a user callable ``obs -> human_action`` (kept for a readable ``repr``)."""

    def __init__(self, fn: HumanPolicy):
        self.fn = fn

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(self.fn(obs), dtype=np.float32)

    def __repr__(self) -> str:
        return f"CallableHuman({getattr(self.fn, '__name__', type(self.fn).__name__)})"


def make_human_policy(spec: HumanPolicySpec, dims: Sequence[int]) -> HumanPolicy:
    """Turn a user spec into a human policy callable.

    :param spec: a shipped oracle name (``"halfcheetah_seed0"``), a scripted human's name
        (``"driver_steady"``), a path to an ``.npz``
        actor or an SB3 model ``.zip``, or a callable from observation to human action.
    :param dims: the human's action indices in the joint action.
    """
    if callable(spec):
        return spec if isinstance(spec, (MLPActorHuman, SB3PolicyHuman, CallableHuman)) else CallableHuman(spec)
    if _is_scripted(spec):
        return scripted_humans()[spec]
    path = _policy_file(spec)
    if path.suffix == ".npz":
        return MLPActorHuman(path, dims)
    return SB3PolicyHuman(path, dims, human_dim=len(dims))


def _is_scripted(spec: HumanPolicySpec) -> bool:
    """Whether ``spec`` names a scripted human. Oracle names and files are tried first, so that
    a MuJoCo domain never imports the MA Highway drivers (and highway-env)."""
    if not isinstance(spec, str) or Path(spec).exists() or (ORACLE_DIR / f"{spec}.npz").exists():
        return False
    return spec in scripted_humans()


def _policy_file(spec: str | Path) -> Path:
    """The ``.npz`` or ``.zip`` file a human policy name or path stands for; errors name ``spec``."""
    path = Path(spec)
    if path.suffix == "" and not path.exists():
        path = oracle_path(str(spec))
    if not path.exists():
        raise FileNotFoundError(f"Human policy file {str(spec)!r} does not exist (relative to {Path.cwd()})")
    if path.suffix not in (".npz", ".zip"):
        raise ValueError(f"Unsupported human policy {str(spec)!r}: expected an .npz actor, an SB3 .zip, or a callable")
    return path


def check_human_policy_spec(spec: HumanPolicySpec) -> None:
    """Check, without loading it, that a human policy spec names something that exists.

    :param spec: as for :func:`make_human_policy`.
    :raises FileNotFoundError: for a missing file or an unknown oracle name (with the closest one).
    :raises ValueError: for a file that is neither an ``.npz`` nor a ``.zip``.
    """
    if callable(spec) or _is_scripted(spec):
        return
    if not isinstance(spec, (str, Path)):
        raise TypeError(f"A human policy is a name, a path or a callable, got {spec!r}")
    _policy_file(spec)
