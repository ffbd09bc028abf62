"""The simplified Fetch model, built at run time from gymnasium-robotics' own assets.

The XML and meshes are read from the installed gymnasium-robotics package (nothing is copied) and edited
with `mujoco.MjSpec`. Every edit, and why (measured in ../shared/spec/fetch.md):

1. margin = gap = 0 on every geom: `mjx.put_model` does not implement plane/mesh margins.
2. Every mesh geom becomes visual only (contype = conaffinity = 0). Body inertias are explicit in the
   XML, so the dynamics do not change; only contacts of meshes are dropped.
3. Collisions are kept only for the object, the two finger boxes, the table box and the floor plane, with
   contype/conaffinity bits chosen so that exactly floor-object, fingers-table, fingers-object and
   table-object can collide (fingers never touch each other or the floor). Slide changes this in edit 7.
4. The mocap weld's eq_data is set to gymnasium's [0,0,0, 0,0,0, 1, 0,0,0, 1] (its `reset_mocap_welds`).
5. Solver: Newton with few iterations (1 iteration blows up: the base slide joints have damping 1e11).
   Pick-and-place: 4 iterations, 8 line-search iterations (the spec's measured setting). Slide: 10 and
   10: with 4 the under-converged friction changes the push (measured with the slide demonstrator in
   MuJoCo C over 512 episodes: final success 0.17 at 4 iterations, 0.24 at 6, 0.28 at 8 to 100, gymnasium
   0.27 over 400 episodes; gymnasium's full model forced to 4 iterations drops to 0.09).
6. Slide only: MJX has no cylinder-box collision, so the puck's cylinder becomes a 16-sided convex prism
   mesh of the same radius and height, with the cylinder's mass and inertia set explicitly.
7. Slide only: the puck rests and slides on an invisible plane at the table's top (a second, invisible
   cylinder geom of the puck's size collides with it, the prism only with the fingers), instead of the prism
   on the table box. MJX and C both have a dedicated plane-cylinder collision routine, where MJX's convex
   prism-box contacts differed from C's. Measured (200 MJX episodes on 2 devices,
   1,000 C, same seeds; before -> after): MJX vs C grip after 20 steps 0.73 -> 0.07 mm; demonstrator success
   C 0.242 -> 0.249 (gymnasium 0.287), MJX 0.185 -> 0.190 (0.220 in a first version that still let the floor
   collide: Slide's MJX rate moves by a few points with any change, see docs/fetch.md); MJX speed: not
   established (one rollout A/B gave 189 -> 260 steps/s, but the shipped model later ran that same rollout
   at 191.5 and 201.6; docs/benchmarks.md). The price: the
   plane has no edge, so a puck pushed off the table (past x 1.95 m or over a side) slides on instead of
   falling. Every goal is on the table (goal x 1.11-1.71 m), so such an episode fails either way unless the
   demonstrator pushes the puck back, which the real table rules out; not counted, but the C success did
   not fall. The floor collides with nothing in Slide (the puck cannot reach it).

Both physics backends (MJX and MuJoCo C) step this same model: before contact they agree to 1e-15 m in
float64, and in float32 to 1e-6 m unless a finger rests on its joint stop (docs/fetch.md); the full gymnasium
model is the oracle of the parity tests.
"""

from __future__ import annotations

import dataclasses
import functools
import os

import mujoco
import numpy as np

# collision bits: object 1, fingers 2, table 4, floor 8 (see edit 3)
_BITS = {
    "object0": (1, 2 | 4 | 8),
    "robot0:r_gripper_finger_link": (2, 1 | 4),
    "robot0:l_gripper_finger_link": (2, 1 | 4),
    "table0": (4, 1 | 2),
    "floor0": (8, 1),
}
FINGER_BIT = _BITS["robot0:r_gripper_finger_link"][0]
SUPPORT_BITS = (16, 32)  # Slide: the puck's support cylinder and the table-top plane collide (edit 7)
PRISM_SIDES = 16


@dataclasses.dataclass(frozen=True)
class TaskSpec:
    """What differs between the two tasks (gymnasium's constructor arguments)."""

    name: str
    xml: str
    initial_qpos: tuple[tuple[str, tuple[float, ...]], ...]
    block_gripper: bool
    gripper_extra_height: float
    target_in_the_air: bool
    target_offset: tuple[float, float, float]
    obj_range: float
    target_range: float
    distance_threshold: float = 0.05
    n_substeps: int = 20
    horizon: int = 50
    gym_id: str = ""
    solver_iterations: int = 4
    ls_iterations: int = 8


PICK_AND_PLACE = TaskSpec(
    name="pick-and-place", xml="pick_and_place.xml",
    initial_qpos=(("robot0:slide0", (0.405,)), ("robot0:slide1", (0.48,)), ("robot0:slide2", (0.0,)),
                  ("object0:joint", (1.25, 0.53, 0.4, 1.0, 0.0, 0.0, 0.0))),
    block_gripper=False, gripper_extra_height=0.2, target_in_the_air=True, target_offset=(0.0, 0.0, 0.0),
    obj_range=0.15, target_range=0.15, gym_id="FetchPickAndPlace-v4",
)
SLIDE = TaskSpec(
    name="slide", xml="slide.xml",
    initial_qpos=(("robot0:slide0", (0.05,)), ("robot0:slide1", (0.48,)), ("robot0:slide2", (0.0,)),
                  ("object0:joint", (1.7, 1.1, 0.41, 1.0, 0.0, 0.0, 0.0))),
    block_gripper=True, gripper_extra_height=-0.02, target_in_the_air=False, target_offset=(0.4, 0.0, 0.0),
    obj_range=0.1, target_range=0.3, gym_id="FetchSlide-v4", solver_iterations=10, ls_iterations=10,
)
TASKS = {spec.name: spec for spec in (PICK_AND_PLACE, SLIDE)}


def assets_dir() -> str:
    """gymnasium-robotics' Fetch asset folder in the installed package (found without importing it: its
    import registers every env and prints a notice)."""
    import importlib.util

    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or spec.origin is None:
        raise ModuleNotFoundError("the Fetch envs build their model from gymnasium-robotics' assets: "
                                  "pip install gymnasium-robotics==1.4.2")
    return os.path.join(os.path.dirname(spec.origin), "envs", "assets", "fetch")


def _prism_mesh(spec: mujoco.MjSpec, radius: float, half_height: float) -> str:
    angles = 2.0 * np.pi * np.arange(PRISM_SIDES) / PRISM_SIDES
    ring = np.stack([radius * np.cos(angles), radius * np.sin(angles)], -1)
    verts = np.concatenate([np.c_[ring, np.full(PRISM_SIDES, -half_height)],
                            np.c_[ring, np.full(PRISM_SIDES, half_height)]])
    mesh = spec.add_mesh()
    mesh.name = "object0_prism"
    mesh.uservert = verts.reshape(-1).tolist()
    return mesh.name


def _cylinder_inertia(mass: float, radius: float, half_height: float) -> np.ndarray:
    h = 2.0 * half_height
    side = mass * (3.0 * radius**2 + h**2) / 12.0
    return np.array([side, side, 0.5 * mass * radius**2])


def _puck_on_table_plane(spec: mujoco.MjSpec) -> None:
    """Edit 7: the puck's support is an invisible cylinder on an invisible plane at the table's top."""
    puck, table = spec.geom("object0"), spec.geom("table0")
    puck.contype, puck.conaffinity = _BITS["object0"][0], FINGER_BIT
    table.contype, table.conaffinity = _BITS["table0"][0], FINGER_BIT
    spec.geom("floor0").contype, spec.geom("floor0").conaffinity = 0, 0
    support, plane = spec.body("object0").add_geom(), spec.worldbody.add_geom()
    support.name, plane.name = "object0_support", "table0_top"
    support.type, plane.type = mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_PLANE
    support.size = [float(puck.size[0]), float(puck.size[1]), 0.0]
    support.mass = 0.0  # the body's inertia is explicit (edit 6)
    top = spec.body("table0").pos[2] + table.pos[2] + table.size[2]
    plane.pos = [spec.body("table0").pos[0], spec.body("table0").pos[1], top]
    plane.size = [float(table.size[0]), float(table.size[1]), 0.05]  # drawing only: a plane collides everywhere
    for geom, like in ((support, puck), (plane, table)):
        geom.friction, geom.solref, geom.solimp, geom.condim = like.friction, like.solref, like.solimp, like.condim
        geom.margin = geom.gap = 0.0
        geom.rgba, geom.group = [0.0, 0.0, 0.0, 0.0], 3
    support.contype, support.conaffinity = SUPPORT_BITS
    plane.contype, plane.conaffinity = SUPPORT_BITS[::-1]


def build_spec(task: TaskSpec) -> mujoco.MjSpec:
    """gymnasium's XML for `task` with the edits of this module's docstring applied (not yet compiled)."""
    spec = mujoco.MjSpec.from_file(os.path.join(assets_dir(), task.xml))
    for geom in spec.geoms:
        geom.margin = 0.0
        geom.gap = 0.0
        name = geom.name
        if name in _BITS:
            geom.contype, geom.conaffinity = _BITS[name]
        elif geom.type == mujoco.mjtGeom.mjGEOM_BOX and geom.parent.name == "table0":
            geom.contype, geom.conaffinity = _BITS["table0"]  # pick-and-place's table geom has no name
        else:
            geom.contype, geom.conaffinity = 0, 0
    if task.name == "slide":
        puck = spec.geom("object0")
        radius, half_height = float(puck.size[0]), float(puck.size[1])
        mass = float(puck.mass)
        puck.type = mujoco.mjtGeom.mjGEOM_MESH
        puck.meshname = _prism_mesh(spec, radius, half_height)
        body = spec.body("object0")
        body.explicitinertial = True
        body.mass = mass
        body.ipos = [0.0, 0.0, 0.0]
        body.iquat = [1.0, 0.0, 0.0, 0.0]
        body.inertia = _cylinder_inertia(mass, radius, half_height).tolist()
    if task.name == "slide":
        _puck_on_table_plane(spec)
    for eq in spec.equalities:
        eq.data = [0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1]
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.iterations = task.solver_iterations
    spec.option.ls_iterations = task.ls_iterations
    return spec


@functools.lru_cache(maxsize=None)
def build_model(task_name: str) -> mujoco.MjModel:
    """The compiled simplified model of `task_name` ("pick-and-place" or "slide"); cached per process."""
    return build_spec(TASKS[task_name]).compile()


def full_gym_model(task_name: str) -> mujoco.MjModel:
    """gymnasium's own (unedited) model, for comparisons."""
    return mujoco.MjModel.from_xml_path(os.path.join(assets_dir(), TASKS[task_name].xml))
