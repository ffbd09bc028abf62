"""Float64 arithmetic inside one part of a float32 JAX program.

The MJX backend can step its physics in float64 while everything around it (env, networks, trainer) stays
float32 (`FetchConfig.mjx_precision`). Tracing under a local `jax.enable_x64(True)` gives float64
operations, but JAX re-binds a traced program's operations whenever it transforms the program again (an
outer `vmap` batching a `lax.scan` body, for one), and it lowers some primitives (`argmin`, `argmax`) by
tracing a helper at lowering time: both happen outside the local context, where float64 literals and
constants become float32 and the program fails ("lax.mul requires arguments to have the same dtypes";
jax-ml/jax#5982).

`float64_call` avoids all of it by making the float64 part one opaque primitive: float32 in and out, a
batching rule of its own (it adds the batch axis to a parameter), and a lowering that traces and lowers
the float64 body under `jax.enable_x64(True)`. Transformations outside never look inside it; no
differentiation rule (the physics is not differentiated). The body is traced when the program is lowered,
so its Python errors surface at `jit(...).lower()` and `make_jaxpr` shows one `float64_call` equation.
`jax.interpreters.batching.primitive_batchers` and `mlir.lower_fun` are JAX's extension points of the
pinned jax 0.10.x (pyproject.toml): rerun tests/test_local_x64.py first after a JAX upgrade.
"""

from __future__ import annotations

import functools
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np
from jax.extend.core import Primitive
from jax.interpreters import batching, mlir

float64_call_p = Primitive("float64_call")
float64_call_p.multiple_results = True


class Body:
    """What a `float64_call` runs (hashable by identity, so it can be a primitive parameter): `one(*args)`
    for one env, `many(*args)` for a leading batch axis; both take and return flat lists of arrays, take
    float32 and return float32, and may compute in float64 inside. `out_avals(args)` gives one env's output
    types for one env's inputs."""

    def __init__(self, one: Callable, many: Callable, out_avals: Callable):
        self.one, self.many, self.out_avals = one, many, out_avals
        self.eager: dict = {}  # batch -> the jitted primitive, for calls outside jit


def _abstract_eval(*avals, body: Body, batch: int | None):
    """batch: None for one env, else the size of every argument's leading axis."""
    if batch is not None and any(not a.shape or a.shape[0] != batch for a in avals):
        raise ValueError(f"float64_call: batch {batch}, argument shapes {[a.shape for a in avals]}")
    per_env = [jax.core.ShapedArray(a.shape if batch is None else a.shape[1:], a.dtype, weak_type=a.weak_type)
               for a in avals]
    lead = () if batch is None else (batch,)
    return [jax.core.ShapedArray(lead + o.shape, o.dtype) for o in body.out_avals(per_env)]


def _batch(args, dims, *, body: Body, batch: int | None):
    size = next(a.shape[d] for a, d in zip(args, dims) if d is not None)
    moved = [jnp.broadcast_to(a, (size, *a.shape)) if d is None else jnp.moveaxis(a, d, 0)
             for a, d in zip(args, dims)]
    if batch is None:
        out = float64_call_p.bind(*moved, body=body, batch=size)
        return out, [0] * len(out)
    # already batched inside: merge the new axis with the existing one (new-major), run, split again
    merged = [a.reshape(size * batch, *a.shape[2:]) for a in moved]
    out = float64_call_p.bind(*merged, body=body, batch=size * batch)
    return [o.reshape(size, batch, *o.shape[1:]) for o in out], [0] * len(out)


def _lowering(ctx, *args, body: Body, batch: int | None):
    def run(*flat):
        out = list(body.one(*flat) if batch is None else body.many(*flat))
        got = [(o.shape, o.dtype) for o in out]
        declared = [(a.shape, a.dtype) for a in ctx.avals_out]
        if got != declared:
            raise TypeError(f"float64_call: the body returned {got}, its abstract evaluation declared {declared}")
        return out

    with jax.enable_x64(True):
        return mlir.lower_fun(run, multiple_results=True)(ctx, *args)


def _impl(*args, body: Body, batch: int | None):
    if batch not in body.eager:
        body.eager[batch] = jax.jit(functools.partial(float64_call_p.bind, body=body, batch=batch))
    with jax.disable_jit(False):  # under disable_jit the jit would call bind, which calls this again
        return body.eager[batch](*args)


float64_call_p.def_abstract_eval(_abstract_eval)
float64_call_p.def_impl(_impl)
batching.primitive_batchers[float64_call_p] = _batch
mlir.register_lowering(float64_call_p, _lowering)


def float64_call(one: Callable, many: Callable) -> Callable:
    """A function of float32 arrays (a pytree) computed as `one` (one env) or, under `vmap`, `many` (a
    leading batch axis), both free to compute in float64 inside; returns float32 like `one`."""
    bodies: dict = {}  # per input tree: its Body and the output tree (set by tracing `one`)

    def body_for(tree) -> tuple[Body, dict]:
        if tree not in bodies:
            out_tree: dict = {}
            shapes: dict = {}

            def flat_one(*flat):
                leaves, out_tree["tree"] = jax.tree.flatten(one(*jax.tree.unflatten(tree, flat)))
                return leaves

            def flat_many(*flat):
                return jax.tree.leaves(many(*jax.tree.unflatten(tree, flat)))

            def out_avals(per_env):
                key = tuple((a.shape, np.dtype(a.dtype), a.weak_type) for a in per_env)
                if key not in shapes:
                    specs = [jax.ShapeDtypeStruct(s, d, weak_type=w) for s, d, w in key]
                    with jax.enable_x64(True):
                        out = jax.eval_shape(flat_one, *specs)
                    shapes[key] = [jax.core.ShapedArray(o.shape, o.dtype) for o in out]
                return shapes[key]

            bodies[tree] = Body(flat_one, flat_many, out_avals), out_tree
        return bodies[tree]

    def call(*args):
        flat, tree = jax.tree.flatten(args)
        body, out_tree = body_for(tree)
        out = float64_call_p.bind(*flat, body=body, batch=None)
        return jax.tree.unflatten(out_tree["tree"], out)

    return call
