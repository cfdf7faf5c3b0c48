"""Optimisers over a GainSpace: optax Adam on the gradient, CMA-ES and random search without.

Every method sees the same batched loss (:func:`tuning.loss.make_loss`) and records a
history of (iteration, wall time, cumulative rollouts, loss, best loss) so that they can
be compared at equal wall-clock budget.

CMA-ES comes from ``cma`` (pycma, N. Hansen's reference implementation): maintained,
NumPy-only and independent of the JAX version, so its ask/tell loop wraps our jitted,
vmapped population loss without coupling the two libraries' release cycles (evosax
would run inside JAX but pins JAX versions).
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax

from tuning.loss import Loss
from usvjax import jit
from usvjax.experiments.runfiles import (
    UnreadableFile,
    atomic_write,
    config_differences,
    dumps,
    name_keys,
    read_npz,
)
from usvjax.validation import integer, real

# optax >= 0.2.5 has optax.tree.norm; global_norm is its deprecated older name
_tree_norm = getattr(getattr(optax, "tree", None), "norm", None) or optax.global_norm

__all__ = ["AdamConfig", "TuneHistory", "adam_tune", "cmaes_tune", "random_search", "MAX_ITERS"]

#: Most optimiser iterations one run may ask for.
MAX_ITERS = 10**6


@dataclass
class TuneHistory:
    method: str
    iteration: list = field(default_factory=list)
    wall_s: list = field(default_factory=list)
    rollouts: list = field(default_factory=list)
    loss: list = field(default_factory=list)
    best_loss: list = field(default_factory=list)
    grad_norm: list = field(default_factory=list)
    rejected: int = 0
    best_theta: list | None = None

    def record(self, it, wall, rollouts, loss, theta, grad_norm=None):
        best = self.best_loss[-1] if self.best_loss else math.inf
        if math.isfinite(loss) and loss < best:
            best, self.best_theta = loss, np.asarray(theta).tolist()
        self.iteration.append(it)
        self.wall_s.append(wall)
        self.rollouts.append(rollouts)
        self.loss.append(loss)
        self.best_loss.append(best)
        self.grad_norm.append(grad_norm)

    def to_dict(self):
        return dict(self.__dict__)

    @classmethod
    def from_dict(cls, d: dict) -> TuneHistory:
        return cls(**{f.name: d[f.name] for f in fields(cls) if f.name in d})


@dataclass(frozen=True)
class AdamConfig:
    iters: int = 100
    lr: float = 0.05
    final_lr_fraction: float = 0.1  # cosine decay to this fraction of lr
    clip_norm: float = 1.0
    checkpoint_every: int = 5

    def validate(self):
        integer(self.iters, "iters", minimum=1, maximum=MAX_ITERS)
        real(self.lr, "lr (learning rate)", positive=True)
        real(self.final_lr_fraction, "final_lr_fraction", nonnegative=True, maximum=1.0)
        real(self.clip_norm, "clip_norm", positive=True)
        integer(self.checkpoint_every, "checkpoint_every", minimum=1)
        return self


def _bar(it, total, loss, gnorm, wall, width=24):
    frac = it / total
    filled = int(frac * width)
    g = "" if gnorm is None else f"  |grad| {gnorm:.3g}"
    return (
        f"\r[{'#' * filled}{'-' * (width - filled)}] {it}/{total}  loss {loss:.5g}{g}  {wall:.0f} s"
    )


def _save_state(path: Path, theta, opt_state, meta: dict) -> None:
    """Checkpoint as data only: arrays in an ``.npz``, the rest as a JSON string in it."""
    leaves = jax.tree_util.tree_leaves(opt_state)
    arrays = {f"opt_state.{i}": np.asarray(x) for i, x in enumerate(leaves)}
    arrays |= {"theta": np.asarray(theta), "__meta__": np.array(dumps(meta, indent=None))}
    atomic_write(path, writer=lambda fh: np.savez(fh, **arrays))


def _load_state(path: Path, theta0, opt_state0, manifest):
    """(theta, opt_state, meta) of a checkpoint of this run; ``None`` if it is unreadable.

    A checkpoint of another configuration raises ``ValueError`` naming the keys.
    """
    try:
        data = read_npz(path)
        meta = json.loads(str(data["__meta__"]))
        theta = data["theta"]
        leaves0, treedef = jax.tree_util.tree_flatten(opt_state0)
        leaves = [data[f"opt_state.{i}"] for i in range(len(leaves0))]
        history = TuneHistory.from_dict(meta["history"])
        iteration, wall = int(meta["iteration"]), float(meta["wall_s"])
    except (UnreadableFile, KeyError, TypeError, ValueError) as err:
        print(f"tune: cannot read {str(path)!r} ({err}); starting afresh", file=sys.stderr)
        return None
    diff = config_differences(meta.get("config", {}), manifest or {})
    if diff:
        raise ValueError(
            f"{path} is a checkpoint of another tuning run (different {name_keys(diff)}); "
            "use a new --out folder or delete the old one"
        )
    shapes_ok = theta.shape == np.shape(theta0) and all(
        np.shape(a) == np.shape(b) for a, b in zip(leaves, leaves0, strict=True)
    )
    if not shapes_ok:
        print(f"tune: {str(path)!r} has the wrong shapes; starting afresh", file=sys.stderr)
        return None
    opt_state = jax.tree_util.tree_unflatten(treedef, [jnp.asarray(x) for x in leaves])
    return jnp.asarray(theta), opt_state, history, iteration, wall


def _jitted_value_and_grad(loss_fn):
    """``jit(value_and_grad(loss_fn))``, built once per loss function.

    A :class:`~tuning.loss.Loss` gives its program of one structure (another seed or
    batch of the same size compiles nothing). Any other function: a resumed or repeated
    run on the same loss traces and compiles nothing again; the program is kept on the
    function itself (a cycle the garbage collector frees with it), not in a global cache
    that would keep every loss and its batch alive.
    """
    if isinstance(loss_fn, Loss):
        return loss_fn.value_and_grad()
    cached = getattr(loss_fn, "_usvjax_value_and_grad", None)
    if cached is not None:
        return cached
    value_and_grad = jit(jax.value_and_grad(loss_fn, has_aux=True))
    try:
        loss_fn._usvjax_value_and_grad = value_and_grad
    except (AttributeError, TypeError):  # a callable without a __dict__: no cache
        pass
    return value_and_grad


def adam_tune(
    loss_fn,
    theta0,
    cfg: AdamConfig,
    batch_size: int,
    *,
    state_path=None,
    manifest: dict | None = None,
    progress: bool = True,
    stop_after: int | None = None,
) -> TuneHistory:
    """Adam (optax) with cosine decay and global-norm clipping; resumable.

    A step whose loss or gradient is non-finite is rejected: the gains stay where they
    were and the step is counted in ``history.rejected``. With ``state_path`` the tuner
    state is saved every ``checkpoint_every`` iterations and a later call resumes from it
    along the same trajectory of iterates, provided the checkpoint records the same
    ``manifest`` (the run's configuration); one of another configuration is refused,
    one that cannot be read is named and the run starts afresh. The checkpoint is data
    only (``.npz`` of arrays, no pickle).

    Args:
        loss_fn: ``theta -> (loss, aux)``, pure (jitted and differentiated here).
        theta0: the initial parameter vector.
        cfg: iterations and optimiser settings (:class:`AdamConfig`).
        batch_size: rollouts per loss evaluation (for the history's rollout count).
        state_path: the checkpoint file; None for none.
        manifest: the run's configuration, recorded in the checkpoint and compared on
            resume.
        progress: a progress bar on stderr.
        stop_after: end after this many iterations (to test resuming).

    Returns:
        The :class:`TuneHistory`, with ``final_theta``.

    Raises:
        ValueError: a bad ``cfg``, or a checkpoint of another configuration.
    """
    cfg.validate()
    schedule = optax.cosine_decay_schedule(cfg.lr, cfg.iters, alpha=cfg.final_lr_fraction)
    opt = optax.chain(optax.clip_by_global_norm(cfg.clip_norm), optax.adam(schedule))
    value_and_grad = _jitted_value_and_grad(loss_fn)
    theta = jnp.asarray(theta0)
    opt_state = opt.init(theta)
    history = TuneHistory("adam")
    start, wall0 = 0, 0.0
    state_path = None if state_path is None else Path(state_path)
    if state_path is not None and state_path.exists():
        saved = _load_state(state_path, theta, opt_state, manifest)
        if saved is not None:
            theta, opt_state, history, start, wall0 = saved
    t0 = time.perf_counter()
    for it in range(start, cfg.iters):
        if stop_after is not None and it >= stop_after:
            break
        (loss, _), grad = value_and_grad(theta)
        loss = float(loss)
        gnorm = float(_tree_norm(grad))
        wall = wall0 + time.perf_counter() - t0
        history.record(it, wall, (it + 1) * batch_size, loss, theta, gnorm)
        if math.isfinite(loss) and math.isfinite(gnorm):
            updates, opt_state = opt.update(grad, opt_state, theta)
            # back to a plain array: the gradient of a loss sharded over devices carries
            # the mesh in its type, and a theta of that type made value_and_grad trace
            # and compile a second time at the second iteration
            theta = jnp.asarray(np.asarray(optax.apply_updates(theta, updates)))
        else:
            history.rejected += 1
        if progress:
            print(_bar(it + 1, cfg.iters, loss, gnorm, wall), end="", file=sys.stderr, flush=True)
        if state_path is not None and ((it + 1) % cfg.checkpoint_every == 0 or it + 1 == cfg.iters):
            meta = {
                "config": manifest or {},
                "iteration": it + 1,
                "history": history.to_dict(),
                "wall_s": wall0 + time.perf_counter() - t0,
            }
            _save_state(state_path, theta, opt_state, meta)
    if progress:
        print(file=sys.stderr)
    history.final_theta = np.asarray(theta).tolist()
    return history


def _population_loss(loss_fn):
    if isinstance(loss_fn, Loss):
        batched = loss_fn.values()
    else:
        batched = jit(jax.vmap(lambda th: loss_fn(th)[0]))

    def evaluate(thetas):
        values = np.asarray(batched(jnp.asarray(np.stack(thetas))))
        return np.where(np.isfinite(values), values, 1e6)  # a diverged candidate is just bad

    return evaluate


def _population_loop(name, evaluate, propose, tell, wall_budget_s, batch_size, max_iters, progress):
    """Propose candidates, evaluate them in one batched call, until the budget is spent."""
    history = TuneHistory(name)
    t0, rollouts = time.perf_counter(), 0
    for it in range(max_iters):
        xs = propose()
        values = evaluate(xs)
        tell(xs, values)
        rollouts += len(xs) * batch_size
        wall = time.perf_counter() - t0
        best = int(np.argmin(values))
        history.record(it, wall, rollouts, float(values[best]), xs[best])
        if progress:
            print(
                f"\r{name} generation {it + 1}  best {history.best_loss[-1]:.5g}  {wall:.0f} s",
                end="",
                file=sys.stderr,
                flush=True,
            )
        if wall >= wall_budget_s:
            break
    if progress:
        print(file=sys.stderr)
    return history


def cmaes_tune(
    loss_fn,
    theta0,
    wall_budget_s: float,
    batch_size: int,
    *,
    sigma0: float = 0.3,
    popsize: int | None = None,
    seed: int = 0,
    max_iters: int = 10_000,
    progress: bool = True,
) -> TuneHistory:
    """CMA-ES (pycma) in log-gain space, run until ``wall_budget_s`` is spent.

    Args:
        loss_fn: ``loss_fn(theta) -> (loss, parts)``, jittable.
        theta0: the initial unconstrained gains.
        wall_budget_s: seconds to spend.
        batch_size: rollouts per loss evaluation (for the progress line).
        sigma0: the initial step size in log-gain units.
        popsize: candidates per generation (None: pycma's default).
        seed: the sampler's seed.
        max_iters: a cap on generations.
        progress: a progress line on stderr.
    """
    import cma

    opts = {"seed": seed + 1, "verbose": -9}
    if popsize:
        opts["popsize"] = popsize
    es = cma.CMAEvolutionStrategy(np.asarray(theta0, float), sigma0, opts)
    return _population_loop(
        "cmaes",
        _population_loss(loss_fn),
        es.ask,
        lambda xs, values: es.tell(xs, values.tolist()),
        wall_budget_s,
        batch_size,
        max_iters,
        progress,
    )


def random_search(
    loss_fn,
    theta0,
    wall_budget_s: float,
    batch_size: int,
    *,
    spread: float = math.log(4.0),
    popsize: int = 12,
    seed: int = 0,
    max_iters: int = 10_000,
    progress: bool = True,
) -> TuneHistory:
    """Log-uniform candidates within a factor e^spread (4x) of the initial gains.

    Args:
        loss_fn: ``loss_fn(theta) -> (loss, parts)``, jittable.
        theta0: the initial unconstrained gains.
        wall_budget_s: seconds to spend.
        batch_size: rollouts per loss evaluation (for the progress line).
        spread: candidates lie within a factor ``e^spread`` of the initial gains.
        popsize: candidates per round.
        seed: the sampler's seed.
        max_iters: a cap on rounds.
        progress: a progress line on stderr.
    """
    rng = np.random.default_rng(seed)
    theta0 = np.asarray(theta0, float)

    def propose():
        return [theta0 + rng.uniform(-spread, spread, theta0.shape) for _ in range(popsize)]

    return _population_loop(
        "random",
        _population_loss(loss_fn),
        propose,
        lambda xs, v: None,
        wall_budget_s,
        batch_size,
        max_iters,
        progress,
    )
