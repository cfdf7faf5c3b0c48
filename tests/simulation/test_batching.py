"""vmap equals a loop, jit equals no-jit, and a new gain value does not recompile."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax

DT, T_FINAL = 2e-3, 0.6


def _setup(ctrl="C4", traj="SET1"):
    controller = usvjax.get_controller(ctrl)
    rollout = usvjax.make_rollout(controller, traj, dt=DT, t_final=T_FINAL)
    gains = controller.default_gains()
    v = usvjax.cybership2()
    eta0, eta_dot0 = usvjax.initial_state(traj)
    return rollout, gains, v, usvjax.disturbance(), eta0, eta_dot0


def _stack(items):
    return jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *items)


@functools.lru_cache(maxsize=1)
def _programs():
    """C4 on SET1 as one rollout and batched over every argument (``in_axes=0``): one
    compiled pair for all the vmap tests below, each of which varies one argument and
    repeats the others (the program is then the same, only the values differ)."""
    rollout = _setup()[0]
    return jax.jit(rollout), jax.jit(jax.vmap(rollout))


def _check_vmap_equals_loop(axis_index, batch):
    _, g, v, d, e0, ed0 = _setup()
    args = [g, v, v, d, e0, ed0]
    one_fn, batched_fn = _programs()
    batched_args = [_stack([a] * len(batch)) for a in args]
    batched_args[axis_index] = _stack(batch)
    got = batched_fn(*batched_args)
    for i, item in enumerate(batch):
        one = list(args)
        one[axis_index] = item
        want = one_fn(*one)
        np.testing.assert_allclose(got.miac[i], want.miac, rtol=1e-12, atol=0)
        np.testing.assert_allclose(got.mean_abs_tau[i], want.mean_abs_tau, rtol=1e-12)
    assert np.unique(np.asarray(got.miac[:, 0])).size == len(batch)  # the batch really varies


def test_vmap_over_plant_parameters():
    v = usvjax.cybership2()
    plants = [v._replace(m=v.m * s, N_r=v.N_r * (2 - s)) for s in (0.8, 1.0, 1.2)]
    _check_vmap_equals_loop(1, plants)


def test_vmap_over_gains():
    g = usvjax.smc_gains()
    gains = [g._replace(Kv=g.Kv * s, delta=g.delta * s) for s in (0.5, 1.0, 2.0)]
    _check_vmap_equals_loop(0, gains)


def test_vmap_over_disturbances():
    _check_vmap_equals_loop(3, [usvjax.disturbance(dm=s, ds=2 - s) for s in (0.0, 0.5, 1.5)])


def test_vmap_over_initial_states():
    e0, _ = usvjax.initial_state("SET1")
    _check_vmap_equals_loop(4, [e0 + jnp.array([dx, -dx, 0.1 * dx]) for dx in (0.0, 0.2, 0.5)])


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_jit_equals_no_jit(mode):
    kw = dict(mode=mode, ts=1e-2) if mode == "sampled" else {}
    # 20 steps (4 samples): every step runs the same code, and operation by operation a
    # C4 step takes about 0.7 s
    rollout = usvjax.make_rollout("C4", "SET2", dt=DT, t_final=0.04, **kw)
    args = (
        usvjax.smc_gains(),
        usvjax.cybership2(),
        usvjax.cybership2(),
        usvjax.disturbance(),
        *usvjax.initial_state("SET2"),
    )
    jitted = jax.jit(rollout)(*args)
    with jax.disable_jit():
        plain = rollout(*args)
    np.testing.assert_allclose(jitted.miac, plain.miac, rtol=1e-12)
    np.testing.assert_allclose(jitted.max_abs_e, plain.max_abs_e, rtol=1e-12)


def test_new_gain_values_do_not_recompile():
    rollout, g, v, d, e0, ed0 = _setup()
    traces = []

    def counted(*args):
        traces.append(1)  # runs only while tracing
        return rollout(*args)

    fn = jax.jit(counted)
    a = fn(g, v, v, d, e0, ed0)
    b = fn(
        g._replace(Kv=g.Kv * 2.0, xi=g.xi * 0.5, Delta=g.Delta * 3.0),
        v._replace(m=v.m * 1.1),
        v,
        usvjax.disturbance(dm=0.3),
        e0 + 0.1,
        ed0,
    )
    assert len(traces) == 1
    assert not np.allclose(a.miac, b.miac)


def test_metrics_only_equals_history_trapezoid():
    # past SET2's joint T1 = 10; the metrics-only program is test_numpy_reference's
    res = usvjax.simulate("C4", "SET2", dt=DT, t_final=14.0, history=True)
    metrics_only = usvjax.simulate("C4", "SET2", dt=DT, t_final=14.0, history=False).metrics
    hist = res.history
    assert hist.t.shape[0] == round(14.0 / DT) + 1
    np.testing.assert_allclose(usvjax.miac(hist.e, DT), metrics_only.miac, rtol=1e-12)
    np.testing.assert_allclose(res.metrics.miac, metrics_only.miac, rtol=1e-14)
    np.testing.assert_allclose(np.max(np.abs(hist.e), axis=0), metrics_only.max_abs_e, rtol=1e-14)
    np.testing.assert_allclose(
        usvjax.simulation.metrics.trapezoid_mean(np.abs(hist.tau), DT),
        metrics_only.mean_abs_tau,
        rtol=1e-12,
    )


@pytest.mark.parametrize(
    "ctrl,n", [("C2", 5), pytest.param("C4", 8, marks=pytest.mark.slow)]
)  # fmt: skip
def test_batch_rollouts_in_blocks_equals_vmap(ctrl, n):
    """Blocks of 4 (with padding when n is not a multiple) give the plain vmap's numbers."""
    rollout, gains, v, dist, eta0, eta_dot0 = _setup(ctrl, "SET2")
    plants = [v._replace(m=v.m * (0.9 + 0.05 * i)) for i in range(n)]
    stacked = _stack(plants)
    in_axes = (None, 0, None, None, None, None)
    args = (gains, stacked, v, dist, eta0, eta_dot0)
    plain = jax.jit(jax.vmap(rollout, in_axes=in_axes))(*args)
    blocked = jax.jit(usvjax.batch_rollouts(rollout, in_axes, block_size=4))(*args)
    for a, b in zip(plain, blocked, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=0)
    with pytest.raises(ValueError, match="block_size"):
        usvjax.batch_rollouts(rollout, in_axes, block_size=0)


def test_blocks_take_pytree_in_axes_shared_wave_frequencies():
    """A batch of seas, phases per rollout and frequencies shared (in_axes None for
    waves.omega): blocks of 2 equal the plain vmap, and a bad axis is refused."""
    from usvjax.elements.waves import wave_components

    rollout = usvjax.make_rollout("C2", "SET1", dt=2e-3, t_final=0.5)
    v = usvjax.cybership2()
    eta0, eta_dot0 = usvjax.initial_state("SET1")

    def sea(i):
        w = wave_components(0.2, 1.5, 0.5, 23.8, 0)
        phase = jax.random.uniform(jax.random.PRNGKey(i), (w.omega.shape[0],), maxval=6.28)
        return usvjax.disturbance(waves=w._replace(cos_phase=jnp.cos(phase),
                                                   sin_phase=jnp.sin(phase)))  # fmt: skip

    seas = jax.vmap(sea)(jnp.arange(5))
    seas = seas._replace(waves=seas.waves._replace(omega=seas.waves.omega[0]))
    dist_axes = jax.tree_util.tree_map(lambda _: 0, seas)
    dist_axes = dist_axes._replace(waves=dist_axes.waves._replace(omega=None))
    in_axes = (None, None, None, dist_axes, None, None)
    args = (usvjax.pid_gains(), v, v, seas, eta0, eta_dot0)
    plain = jax.jit(jax.vmap(rollout, in_axes=in_axes))(*args)
    blocked = jax.jit(usvjax.batch_rollouts(rollout, in_axes, block_size=2))(*args)
    for a, b in zip(plain, blocked, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=0)
    assert len(set(np.asarray(plain.miac)[:, 0].tolist())) == 5  # five different seas
    with pytest.raises(ValueError, match="in_axes of 0 or None"):
        usvjax.batch_rollouts(rollout, (None, None, None, 1, None, None), block_size=2)(*args)


def test_fusion_boundary_is_the_identity_and_differentiable():
    from usvjax.backend.fusion import materialize

    def f(x, t):
        return jnp.sum(materialize((jnp.sin(x), jnp.cos(x)), t)[0] * x)

    x = jnp.linspace(0.0, 1.0, 7)
    np.testing.assert_allclose(jax.jit(f)(x, 0.5), jnp.sum(jnp.sin(x) * x), rtol=1e-15)
    g = jax.jit(jax.grad(f))(x, 0.5)
    np.testing.assert_allclose(g, jnp.sin(x) + x * jnp.cos(x), rtol=1e-14)
    assert "conditional" in jax.jit(f).lower(x, 0.5).compile().as_text()


def test_fusion_boundary_copies_nothing():
    """The batched boundary is a cond that returns its operands' buffers: no copy kernels."""
    from usvjax.backend.fusion import materialize

    def f(x, t):
        s, c, e = materialize((jnp.sin(x), jnp.cos(x), jnp.exp(x)), t)
        return s * c + e, s - c * e

    hlo = jax.jit(jax.vmap(f, in_axes=(0, None))).lower(jnp.ones(64), 0.5).compile().as_text()
    assert " conditional(" in hlo
    assert " copy(" not in hlo


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_fusion_boundaries_do_not_change_the_numbers(mode):
    ts = 0.01 if mode == "sampled" else None
    _, gains, v, dist, eta0, eta_dot0 = _setup("C4", "SET2")
    args = (gains, v, v, dist, eta0, eta_dot0)
    # a batch's form (inlined stages), none, and one rollout's (looped stages), with them
    forms = ({"fusion_boundaries": True}, {"fusion_boundaries": False}, {"single": True})
    runs = [
        jax.jit(
            usvjax.make_rollout("C4", "SET2", dt=DT, t_final=T_FINAL, mode=mode, ts=ts, **form)
        )(*args)
        for form in forms
    ]
    for other in runs[1:]:
        for a, b in zip(runs[0], other, strict=True):
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=0)


def test_boundaries_keep_booleans():
    from usvjax.backend.fusion import materialize

    def f(x, t):
        flag, y = materialize((x > 0.5, 2.0 * x), t)
        return jnp.where(flag, y, -y)

    x = jnp.linspace(0.0, 1.0, 5)
    np.testing.assert_array_equal(jax.jit(f)(x, 0.5), jnp.where(x > 0.5, 2 * x, -2 * x))


def test_cotangent_boundary_is_the_identity_in_every_mode():
    """Values, reverse- and forward-mode derivatives as without it; a cond only under grad."""
    from usvjax.backend.fusion import materialize_cotangent

    def f(x, t):
        y = materialize_cotangent((jnp.sin(x), x * x), t)
        return jnp.sum(y[0] * y[1] + y[0])

    def plain(x):
        return jnp.sum(jnp.sin(x) * x * x + jnp.sin(x))

    x = jnp.linspace(-1.0, 1.0, 7)
    np.testing.assert_allclose(jax.jit(f)(x, 0.5), plain(x), rtol=1e-15)
    np.testing.assert_allclose(jax.jit(jax.grad(f))(x, 0.5), jax.grad(plain)(x), rtol=1e-14)
    v = jnp.cos(3.0 * x)
    fwd = jax.jit(lambda x: jax.jvp(lambda z: f(z, 0.5), (x,), (v,))[1])(x)
    np.testing.assert_allclose(fwd, jax.jvp(plain, (x,), (v,))[1], rtol=1e-14)
    assert "conditional" not in jax.jit(f).lower(x, 0.5).compile().as_text()
    assert "conditional" in jax.jit(jax.grad(f)).lower(x, 0.5).compile().as_text()


@pytest.mark.slow  # two C4 reverse-mode compiles, ~35 s
def test_boundaries_do_not_change_the_gradient():
    """d MIAC / d gains through the rollout, with and without every fusion boundary."""
    _, gains, v, dist, eta0, eta_dot0 = _setup("C4", "SET1")

    def smooth_miac(fb):
        rollout = usvjax.make_rollout(
            "C4", "SET1", dt=DT, t_final=T_FINAL, abs_smoothing=(1e-6,) * 3,
            checkpoint=True, fusion_boundaries=fb,
        )  # fmt: skip

        def loss(Kv):
            g = gains._replace(Kv=Kv)
            return jnp.sum(rollout(g, v, v, dist, eta0, eta_dot0).smooth_miac)

        return jax.jit(jax.grad(loss))(gains.Kv)

    np.testing.assert_allclose(smooth_miac(True), smooth_miac(False), rtol=1e-10)


def test_smoothing_as_a_value_is_the_built_in_one():
    """A call's ``smoothing`` (values: another eps compiles nothing) gives the numbers of
    the same eps built in (``abs_smoothing``); anything but 3 values is refused."""
    eps = (1e-4, 2e-4, 5e-5)
    kw = {"dt": 1e-2, "t_final": 0.5}
    args = (usvjax.pid_gains(), usvjax.cybership2(), usvjax.cybership2(), usvjax.disturbance(),
            *usvjax.initial_state("SET1"))  # fmt: skip
    built = jax.jit(usvjax.make_rollout("C2", "SET1", abs_smoothing=eps, **kw))(*args)
    plain = usvjax.make_rollout("C2", "SET1", **kw)
    given = jax.jit(lambda e: plain(*args, smoothing=e))(jnp.asarray(eps))
    np.testing.assert_allclose(given.smooth_miac, built.smooth_miac, rtol=1e-15)
    assert np.all(np.asarray(given.smooth_miac) < np.asarray(given.miac))
    with pytest.raises(ValueError, match="smoothing must be 3 values"):
        plain(*args, smoothing=jnp.ones(2))


def _batched_value_and_grad(ctrl, checkpoint=True, n=6, threshold=None):
    """Compiled value-and-grad of a batch's summed smoothed MIAC w.r.t. shared gains."""
    kwargs = {} if threshold is None else {"divergence_threshold": threshold}
    rollout = usvjax.make_rollout(
        ctrl, "SET1", dt=1e-2, t_final=0.5, abs_smoothing=(1e-4,) * 3,
        checkpoint=checkpoint, **kwargs,
    )  # fmt: skip
    gains = usvjax.get_controller(ctrl).default_gains()
    v, dist = usvjax.cybership2(), usvjax.disturbance()
    eta0, eta_dot0 = usvjax.initial_state("SET1")
    eta0s = jnp.asarray(eta0) + 0.05 * jnp.arange(n)[:, None] ** 2  # the last ones far off

    def loss(g):
        copies = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (n, *jnp.shape(a))), g)
        batched = jax.vmap(rollout, in_axes=(0, None, None, None, 0, None))
        m = batched(copies, v, v, dist, eta0s, eta_dot0)
        return jnp.sum(m.smooth_miac), m.diverged

    compiled = jax.jit(jax.value_and_grad(loss, has_aux=True)).lower(gains).compile()
    (value, diverged), grad = compiled(gains)
    return compiled.as_text(), value, diverged, grad


def _assert_same_gradient(a, b, rtol=1e-12):
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        np.testing.assert_allclose(x, y, rtol=rtol, atol=0)


@pytest.mark.slow
def test_split_gains_and_shared_trig_coefficients_in_reverse_mode(monkeypatch):
    """Per-axis gains split before the scan, and the sin/cos derivative coefficients
    formed once, give the same gradient with fewer pads and range reductions."""
    import usvjax.backend.context as context
    import usvjax.backend.trig as trig
    import usvjax.simulation.rollout as rollout
    from usvjax.backend.fusion import materialize

    text, value, _, grad = _batched_value_and_grad("C2")

    with monkeypatch.context() as m:
        m.setattr(rollout, "split_per_axis_gains", lambda g: g)
        text_unsplit, value_unsplit, _, grad_unsplit = _batched_value_and_grad("C2")

    def unshared(x, token=None, *, boundary=False):  # the pair without the custom rule
        s_c = trig._sin_cos(x)
        return materialize(s_c, token) if boundary else s_c

    with monkeypatch.context() as m:
        m.setattr(trig, "sin_cos", unshared)
        m.setattr(context, "sin_cos", unshared)
        text_unshared, value_unshared, _, grad_unshared = _batched_value_and_grad("C2")

    np.testing.assert_allclose(value_unsplit, value, rtol=1e-13)
    np.testing.assert_allclose(value_unshared, value, rtol=1e-13)
    _assert_same_gradient(grad_unsplit, grad)
    _assert_same_gradient(grad_unshared, grad)
    assert text.count(" pad(") < text_unsplit.count(" pad(")
    assert text.count("round-nearest-even(") < text_unshared.count("round-nearest-even(")


@pytest.mark.slow
def test_checkpoint_saves_the_guard_flag_and_keeps_the_gradient(monkeypatch):
    """Reverse mode through the divergence guard: checkpointed (flag saved, flag
    recomputed) and not checkpointed give one gradient, also with members diverging."""
    import usvjax.simulation.scan as scan

    text, _, diverged, grad = _batched_value_and_grad("C2", threshold=0.3)
    assert 0 < int(np.sum(diverged)) < diverged.size  # some members freeze, some do not
    _, _, diverged_plain, grad_plain = _batched_value_and_grad("C2", False, threshold=0.3)
    with monkeypatch.context() as m:
        m.setattr(scan, "_checkpointed", jax.checkpoint)
        text_recomputed, _, _, grad_recomputed = _batched_value_and_grad("C2", threshold=0.3)
    np.testing.assert_array_equal(diverged_plain, diverged)
    _assert_same_gradient(grad_plain, grad)
    _assert_same_gradient(grad_recomputed, grad)
    # the saved flag spares the reverse loop the finiteness test of every state leaf
    assert text.count(" is-finite(") < text_recomputed.count(" is-finite(")


@pytest.mark.slow
def test_generic_devices_give_the_cpu_devices_numbers():
    """The plain formulation a GPU or TPU gets (jnp sin/cos, no fusion boundaries) gives
    the numbers of the XLA:CPU devices, to the trig's rounding."""
    # the batch of test_vmap_over_plant_parameters: its CPU program is compiled once
    rollout, gains, v, dist, eta0, eta_dot0 = _setup()
    generic = usvjax.make_rollout("C4", "SET1", dt=DT, t_final=T_FINAL, backend="gpu")
    assert (rollout.devices, generic.devices) == ("cpu", "generic")
    plants = _stack([v._replace(m=v.m * s, N_r=v.N_r * (2 - s)) for s in (0.8, 1.0, 1.2)])
    in_axes = (None, 0, None, None, None, None)
    args = (gains, plants, v, dist, eta0, eta_dot0)
    cpu, gen = (jax.jit(jax.vmap(r, in_axes=in_axes)).lower(*args) for r in (rollout, generic))
    a, b = cpu.compile()(*args), gen.compile()(*args)
    np.testing.assert_allclose(b.miac, a.miac, rtol=1e-11, atol=0)
    np.testing.assert_allclose(b.mean_abs_tau, a.mean_abs_tau, rtol=1e-11, atol=0)
    # the boundaries are lax.conds (stablehlo.case); the plain formulation has none
    assert cpu.as_text().count("stablehlo.case") > 0
    assert gen.as_text().count("stablehlo.case") == 0
