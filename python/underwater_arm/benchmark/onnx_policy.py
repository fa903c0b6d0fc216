"""Submitted policies as data: an ONNX graph from observation to action plus a JSON sidecar
(docs/leaderboard.md, "Submission format"). Scoring one runs the graph in ONNX Runtime; nothing
from the submission is imported, unpickled or executed as Python.

The sidecar of ``policy.onnx`` is ``policy.onnx.json`` (format ``uwarm-onnx-policy/1``,
schema ``onnx_sidecar_schema.json`` in this package). The harness

1. normalises the observation if the sidecar says so, as SB3's ``VecNormalize`` does:
   x = clip((o − mean)/√(var + ε), −clip, clip), in float64;
2. runs the graph on x (cast to the graph's input type, float32 or float64), one row per env;
3. clips the output to the action space [−1, 1]ⁿ (normalised torques);
4. holds that action for ``action_repeat`` env steps (:mod:`.action_repeat`);
5. for a residual agent, adds it as a bounded correction to the built-in base controller's
   action, computed every step by the project's own code (:mod:`.residual`).
"""

from __future__ import annotations

import hashlib
import json
import math
from importlib import resources
from pathlib import Path

import numpy as np

from .action_repeat import HeldActionPolicy, check_action_repeat, control_rate_hz
from .builtin import BUILTIN, PolicySpecError, load_builtin_policy

SIDECAR_FORMAT = "uwarm-onnx-policy/1"
#: Largest ONNX file accepted (bytes); a policy MLP is a few hundred kB.
MAX_ONNX_BYTES = 256 * 1024 * 1024
#: Operator domains a graph may use (the standard ONNX operators).
ALLOWED_DOMAINS = ("", "ai.onnx", "ai.onnx.ml")
#: Operators refused in a policy graph: control flow (a loop with a huge trip count would hang the
#: scorer; a feed-forward policy needs none).
REFUSED_OPS = ("Loop", "Scan", "If", "SequenceMap")
#: Largest number of nodes in a policy graph.
MAX_NODES = 100_000
#: Observation and action sizes of the protocol-v1 envs (7n and n for n = 6 joints).
OBS_DIM, ACT_DIM = 42, 6


def sidecar_path(onnx_path: "str | Path") -> Path:
    """``policy.onnx`` → ``policy.onnx.json``."""
    p = Path(onnx_path)
    return p.with_name(p.name + ".json")


def sidecar_schema() -> dict:
    return json.loads(resources.files(__package__).joinpath("onnx_sidecar_schema.json").read_text("utf-8"))


def _reject_constant(tok: str):
    raise ValueError(f"non-finite number {tok} (JSON has no NaN or Infinity)")


def load_json_strict(path: Path, what: str = "file"):
    """Parse a JSON file, refusing empty files, NaN/Infinity tokens and bad UTF-8 with one
    :class:`PolicySpecError` line naming the file."""
    try:
        text = path.read_text("utf-8")
    except UnicodeDecodeError as exc:
        raise PolicySpecError(f"{path}: {what} is not UTF-8 text: {exc}") from None
    except OSError as exc:
        raise PolicySpecError(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    if not text.strip():
        raise PolicySpecError(f"{path}: {what} is empty")
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except (json.JSONDecodeError, ValueError) as exc:
        raise PolicySpecError(f"{path}: {what} is not valid JSON: {exc}") from None


def minimal_sidecar_text(name: str = "My agent") -> str:
    """The smallest valid sidecar, for error messages and docs."""
    return json.dumps({"format": SIDECAR_FORMAT, "name": name, "observation_normalization": None,
                       "action_repeat": 1, "training_budget": {"env_steps": 1000000, "wall_time_s": 3600.0,
                                                               "machine": {"platform": "Linux-x86_64", "cpu_count": 2}}})


def check_sidecar(meta, file: str = "<sidecar>") -> dict:
    """Validate a sidecar against the schema and the array sizes; PolicySpecError naming the
    first bad field."""
    import jsonschema

    v = jsonschema.Draft202012Validator(sidecar_schema())
    errs = sorted(v.iter_errors(meta), key=lambda e: list(map(str, e.absolute_path)))
    if errs:
        e = errs[0]
        field = "/".join(map(str, e.absolute_path)) or "(top level)"
        raise PolicySpecError(f"{file}: field '{field}': {e.message}")
    bad = _first_non_finite(meta)
    if bad is not None:
        raise PolicySpecError(f"{file}: field '{bad}': non-finite number")
    norm = meta.get("observation_normalization")
    if norm is not None:
        for k in ("mean", "var"):
            if len(norm[k]) != OBS_DIM:
                raise PolicySpecError(f"{file}: field 'observation_normalization/{k}': expected {OBS_DIM} "
                                      f"numbers (one per observation entry), got {len(norm[k])}")
        # VecNormalize divides by √(var + ε): what must be positive is var + ε (a fixed scale s is
        # often stored as var = s² − ε, slightly negative for s² < ε).
        bad = [i for i, v in enumerate(norm["var"]) if not v + norm["epsilon"] > 0]
        if bad:
            raise PolicySpecError(f"{file}: field 'observation_normalization/var/{bad[0]}': "
                                  f"{norm['var'][bad[0]]} + epsilon {norm['epsilon']} is not > 0 "
                                  "(the divisor √(var + epsilon) must be positive)")
    kind = meta.get("kind")
    if meta.get("residual") and kind not in (None, "residual-rl"):
        raise PolicySpecError(f"{file}: field 'kind': a policy with a 'residual' base is of kind 'residual-rl', got {kind!r}")
    if kind == "residual-rl" and not meta.get("residual"):
        raise PolicySpecError(f"{file}: field 'residual': kind 'residual-rl' needs {{\"base\": ..., \"bound\": ...}}")
    if kind in (None, "rl", "residual-rl") and meta.get("training_budget") is None:
        raise PolicySpecError(f"{file}: field 'training_budget': an RL policy states its training budget "
                              "(env_steps, wall_time_s, machine); use kind 'other' for a policy that was not trained")
    return meta


def _first_non_finite(x, path=""):
    if isinstance(x, float) and not math.isfinite(x):
        return path or "(top level)"
    if isinstance(x, dict):
        for k, v in x.items():
            r = _first_non_finite(v, f"{path}/{k}" if path else str(k))
            if r is not None:
                return r
    if isinstance(x, list):
        for i, v in enumerate(x):
            r = _first_non_finite(v, f"{path}/{i}" if path else str(i))
            if r is not None:
                return r
    return None


def read_sidecar(onnx_path: "str | Path") -> dict:
    """The checked sidecar of ``onnx_path``; a missing one is refused with the text to write."""
    side = sidecar_path(onnx_path)
    if not side.is_file():
        raise PolicySpecError(f"{onnx_path}: no sidecar {side}; write one (docs/leaderboard.md, 'Policy sidecar'), "
                              f"at least: {minimal_sidecar_text(Path(onnx_path).stem)}")
    return check_sidecar(load_json_strict(side, "policy sidecar"), str(side))


def sha256_file(path: "str | Path") -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def check_graph(path: "str | Path"):
    """Open an ONNX file as data and check it is a self-contained policy graph: parses, passes
    ``onnx.checker``, standard operators only, no external-data references, one input of shape
    (N, 42) and one output of shape (N, 6), float32 or float64. Returns the ModelProto."""
    import onnx

    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise PolicySpecError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if size == 0:
        raise PolicySpecError(f"{p}: empty file, not an ONNX model")
    if size > MAX_ONNX_BYTES:
        raise PolicySpecError(f"{p}: {size} bytes, more than the {MAX_ONNX_BYTES} an ONNX policy may have")
    try:
        model = onnx.load(str(p), load_external_data=False)
    except Exception as exc:  # protobuf DecodeError and friends: a corrupt file
        raise PolicySpecError(f"{p}: not a valid ONNX model ({type(exc).__name__}: {str(exc)[:200]})") from None
    for t in list(model.graph.initializer):
        if t.data_location == onnx.TensorProto.EXTERNAL:
            raise PolicySpecError(f"{p}: tensor {t.name!r} refers to external data; export a self-contained file")
    doms = sorted({op.domain for op in model.opset_import} | {n.domain for n in model.graph.node})
    bad = [d for d in doms if d not in ALLOWED_DOMAINS]
    if bad:
        raise PolicySpecError(f"{p}: operator domain(s) {bad} are not standard ONNX; only {list(ALLOWED_DOMAINS)} run")
    if model.functions:
        raise PolicySpecError(f"{p}: the graph defines local functions; export a flat graph of standard operators")
    if len(model.graph.node) > MAX_NODES:
        raise PolicySpecError(f"{p}: {len(model.graph.node)} nodes, more than the {MAX_NODES} a policy graph may have")
    ctl = sorted({n.op_type for n in model.graph.node if n.op_type in REFUSED_OPS})
    if ctl:
        raise PolicySpecError(f"{p}: control-flow operator(s) {ctl} are refused in a policy graph")
    try:
        onnx.checker.check_model(model)
    except Exception as exc:
        raise PolicySpecError(f"{p}: not a valid ONNX model ({str(exc).splitlines()[0][:200]})") from None
    init = {t.name for t in model.graph.initializer}
    inputs = [i for i in model.graph.input if i.name not in init]
    if len(inputs) != 1 or len(model.graph.output) != 1:
        raise PolicySpecError(f"{p}: expected one input (observation) and one output (action), got "
                              f"{len(inputs)} input(s) and {len(model.graph.output)} output(s)")
    for vi, n, what in ((inputs[0], OBS_DIM, "input (observation)"), (model.graph.output[0], ACT_DIM, "output (action)")):
        tt = vi.type.tensor_type
        if tt.elem_type not in (onnx.TensorProto.FLOAT, onnx.TensorProto.DOUBLE):
            raise PolicySpecError(f"{p}: {what} {vi.name!r} must be float32 or float64")
        dims = [d.dim_value if d.HasField("dim_value") else None for d in tt.shape.dim]
        if len(dims) != 2 or dims[1] not in (n, None):
            raise PolicySpecError(f"{p}: {what} {vi.name!r} must have shape (N, {n}), got {dims}")
    return model


def normalization_tuple(norm: dict | None):
    """(mean, var, clip, ε) as float64 arrays/floats, or None."""
    if not norm:
        return None
    return (np.asarray(norm["mean"], np.float64), np.asarray(norm["var"], np.float64), float(norm["clip"]),
            float(norm["epsilon"]))


def normalize_obs(obs: np.ndarray, norm) -> np.ndarray:
    """VecNormalize's observation normalisation: clip((o − mean)/√(var + ε), −clip, clip), float64
    (``norm`` from :func:`normalization_tuple`; None: unchanged)."""
    if norm is None:
        return obs
    mean, var, clip, eps = norm
    return np.clip((obs - mean) / np.sqrt(var + eps), -clip, clip)


class OnnxPolicy:
    """An ONNX policy graph run by ONNX Runtime (CPU, one thread) with the sidecar's observation
    normalisation; SB3-style ``predict`` on one observation (42,) or a batch (N, 42)."""

    supports_batch = True

    def __init__(self, path: "str | Path", normalization: dict | None = None, name: str | None = None):
        import onnxruntime as ort

        self.path = Path(path)
        check_graph(self.path)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        opts.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(str(self.path), sess_options=opts, providers=["CPUExecutionProvider"])
        except Exception as exc:
            raise PolicySpecError(f"{self.path}: ONNX Runtime cannot load it ({str(exc).splitlines()[0][:200]})") from None
        i, o = self.session.get_inputs()[0], self.session.get_outputs()[0]
        self.input_name, self.output_name = i.name, o.name
        self.input_dtype = np.float64 if i.type == "tensor(double)" else np.float32
        self.name = name or self.path.stem
        self.norm = normalization_tuple(normalization)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        return normalize_obs(obs, self.norm)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        x = np.asarray(obs, dtype=np.float64)
        single = x.ndim == 1
        x2 = x[None, :] if single else x
        if x2.ndim != 2 or x2.shape[1] != OBS_DIM:
            raise ValueError(f"observation must have shape ({OBS_DIM},) or (N, {OBS_DIM}), got {x.shape}")
        y = self.session.run([self.output_name], {self.input_name: self.normalize(x2).astype(self.input_dtype)})[0]
        y = np.asarray(y)
        if y.shape != (x2.shape[0], ACT_DIM):
            raise ValueError(f"{self.path}: graph returned shape {y.shape}, expected ({x2.shape[0]}, {ACT_DIM})")
        if not np.all(np.isfinite(y)):
            raise ValueError(f"{self.path}: graph returned a non-finite action")
        y = np.clip(y, -1.0, 1.0)
        return (y[0] if single else y), state


def describe_onnx(spec: str) -> dict:
    """The ``policy`` block of a result for an ONNX policy, from its sidecar and the file's hash
    (reads JSON and bytes only)."""
    p = Path(spec)
    meta = read_sidecar(p)
    k = check_action_repeat(meta["action_repeat"], f"{sidecar_path(p)}: field 'action_repeat'")
    info = {"spec": spec, "label": str(meta.get("name") or p.stem), "format": "onnx",
            "kind": meta.get("kind") or ("residual-rl" if meta.get("residual") else "rl"),
            "action_repeat": k, "control_rate_hz": control_rate_hz(k),
            "observation_normalization": meta.get("observation_normalization") is not None,
            "onnx_sha256": sha256_file(p)}
    want = (meta.get("onnx") or {}).get("sha256")
    if want and want != info["onnx_sha256"]:
        raise PolicySpecError(f"{sidecar_path(p)}: field 'onnx/sha256' is {want} but {p} hashes to {info['onnx_sha256']}")
    if meta.get("algorithm"):
        info["algorithm"] = meta["algorithm"]
    if meta.get("training_budget"):
        info["training_budget"] = meta["training_budget"]
    if meta.get("residual"):
        info["residual"] = meta["residual"]
    return info


def load_onnx_policy(spec: str):
    """(policy, info) for ``PATH.onnx``: the graph, held for ``action_repeat`` steps, on top of
    the built-in base controller for a residual agent."""
    from .residual import ResidualPolicy

    info = describe_onnx(spec)
    meta = read_sidecar(spec)
    pol = OnnxPolicy(spec, meta.get("observation_normalization"), name=info["label"])
    agent = HeldActionPolicy(pol, info["action_repeat"]) if info["action_repeat"] > 1 else pol
    if info.get("residual"):
        r = info["residual"]
        return ResidualPolicy(load_builtin_policy(r["base"]), agent, r["bound"], name=info["label"]), info
    return agent, info


__all__ = ["BUILTIN", "OnnxPolicy", "SIDECAR_FORMAT", "check_graph", "check_sidecar", "describe_onnx",
           "load_onnx_policy", "read_sidecar", "sidecar_path"]
