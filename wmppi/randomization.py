"""Domain randomization of a simulator's worlds: each world's masses, frictions and sizes drawn from the actors'
``randomize`` sections."""

from __future__ import annotations

import newton
import numpy as np

from wmppi.actors import ObjectConfig

__all__ = ["randomize_worlds"]


def randomize_worlds(sim, seed: int, *, enabled: bool = True) -> dict[str, np.ndarray]:
    """Draw each world's mass, friction and size from the actors' ``randomize`` sections (or restore).

    Returns the per-world scales drawn, by ``"actor.mass"``, ``"actor.friction"``, ``"actor.size"``.
    ``sim`` is a :class:`wmppi.simulator.Simulator`. The model arrays are edited in place (a captured graph stays
    valid) and the solver notified.

    A resized free object is lifted at each reset by its size change from the nominal size (a world's
    ball of radius r starts at the observed height + r - r_nominal). The observation is taken as the
    nominal object: a world whose object is smaller or larger than nominal, which the planner cannot know,
    starts every rollout's object that much below or above its rest height.
    """
    rng = np.random.default_rng(seed)
    K = sim.world_count
    nominal = sim._nominal
    arrays = {name: value.copy() for name, value in nominal.items()}
    offsets = np.zeros((K, sim.coords_per_world), dtype=np.float32)
    drawn = {}
    for actor in sim.task.robots + sim.task.objects:
        r = actor.randomize
        shapes = sim._actor_shapes.get(actor.name, [])
        bodies = sim._actor_bodies.get(actor.name, [])
        if not enabled:
            continue
        if r.mass > 0.0 and bodies:
            scale = rng.uniform(1.0 - r.mass, 1.0 + r.mass, K)
            drawn[f"{actor.name}.mass"] = scale
            for b in bodies:
                idx = np.arange(K) * sim.bodies_per_world + b
                arrays["body_mass"][idx] *= scale
                arrays["body_inv_mass"][idx] /= scale
                arrays["body_inertia"][idx] *= scale[:, None, None]
                arrays["body_inv_inertia"][idx] /= scale[:, None, None]
        if r.friction > 0.0 and shapes:
            scale = rng.uniform(1.0 - r.friction, 1.0 + r.friction, K)
            drawn[f"{actor.name}.friction"] = scale
            for s in shapes:
                arrays["shape_material_mu"][np.arange(K) * sim.shapes_per_world + s] *= scale
        if r.size_sigma > 0.0 and isinstance(actor, ObjectConfig) and shapes:
            s = shapes[0]
            idx = np.arange(K) * sim.shapes_per_world + s
            base = nominal["shape_scale"][idx]
            noise = rng.normal(0.0, r.size_sigma, (K, 3))
            if actor.shape == "box":
                noise *= 0.5  # sigma is on the full extent; shape_scale holds half extents
            elif actor.shape == "sphere":
                noise[:, 1:] = noise[:, :1]
            else:
                noise[:, 1] *= 0.5
                noise[:, 2] = 0.0
            new = np.maximum(base + noise, 0.5 * base)
            arrays["shape_scale"][idx] = new
            ratio = (new / np.maximum(base, 1e-9)).max(axis=1)
            arrays["shape_collision_radius"][idx] = nominal["shape_collision_radius"][idx] * ratio
            drawn[f"{actor.name}.size"] = new
            if bodies and not actor.fixed:
                # the object rests on the ground with its own half height; inertia follows the size
                half_height = {"box": 2, "sphere": 0, "cylinder": 1}[actor.shape]
                lift = new[:, half_height] - base[:, half_height]
                offsets[:, sim.coord_index(actor.name) + 2] = lift
                b = bodies[0]
                bidx = np.arange(K) * sim.bodies_per_world + b
                grow = (new / np.maximum(base, 1e-9)).mean(axis=1) ** 2
                arrays["body_inertia"][bidx] *= grow[:, None, None]
                arrays["body_inv_inertia"][bidx] /= grow[:, None, None]
    for name, value in arrays.items():
        getattr(sim.model, name).assign(value)
    sim.coord_offsets.assign(offsets)
    sim.solver.notify_model_changed(newton.ModelFlags.BODY_INERTIAL_PROPERTIES | newton.ModelFlags.SHAPE_PROPERTIES)
    return drawn
