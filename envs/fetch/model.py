"""The simplified Fetch model, built at run time from gymnasium-robotics' own assets.

The XML and meshes are read from the installed gymnasium-robotics package (nothing is copied) and edited
with `mujoco.MjSpec`. Every edit, and why (measured in ../shared/spec/fetch.md):

1. margin = gap = 0 on every geom, except Slide's finger boxes, which keep gymnasium's 1 mm: `mjx.put_model`
   does not implement mesh margins, and MJX's box-box routine ignores margins (a finger box 0.5 mm above a
   box: no contact in MJX, 0.5 mm in C), so pick-and-place (fingers on a box object) has none. In Slide the
   fingers meet the puck (a cylinder, `mjx_colliders.py`) and the table-top plane of edit 7 (plane-box, whose
   MJX routine `mjx_colliders.py` replaces with one that keeps C's contacts within the margin). Why keep it:
   zeroing every margin took the Slide demonstrator's success from 0.257 to 0.227 on gymnasium's full model
   (MuJoCo C, 2,000 episodes), and keeping the margin on the finger-puck pairs alone did not restore it
   (docs/fetch.md).
2. Every mesh geom becomes visual only (contype = conaffinity = 0). Body inertias are explicit in the
   XML, so the dynamics do not change; only contacts of meshes are dropped.
3. Collisions are kept only for the object, the two finger boxes, the table box and the floor plane, with
   contype/conaffinity bits chosen so that exactly floor-object, fingers-table, fingers-object and
   table-object can collide (fingers never touch each other or the floor). Slide changes the table's
   pairs in edit 7.
4. The mocap weld's eq_data is set to gymnasium's [0,0,0, 0,0,0, 1, 0,0,0, 1] (its `reset_mocap_welds`).
5. Solver: Newton with few iterations (1 iteration blows up: the base slide joints have damping 1e11).
   Pick-and-place: 4 iterations, 8 line-search iterations (the spec's measured setting). Slide: 10 and
   10: with 4 the under-converged friction changes the push (measured with the slide demonstrator in
   MuJoCo C over 512 episodes: final success 0.17 at 4 iterations, 0.24 at 6, 0.28 at 8 to 100, gymnasium
   0.27 over 400 episodes; gymnasium's full model forced to 4 iterations drops to 0.09).
6. Slide only: the puck stays gymnasium's cylinder. MJX 3.11 has no cylinder-box collision, so
   `envs/fetch/mjx_colliders.py` adds one to MJX's table (MuJoCo C has its own). Until 2026-12-15 the puck
   was a 16-sided convex prism mesh here, and MJX's general convex routine for the two finger-prism pairs
   took about half of Slide's MJX step (docs/benchmarks.md).
7. Slide only: the puck and the fingers meet an invisible plane at the table's top instead of the table
   box, which collides with nothing: MJX and C have dedicated plane-cylinder routines (MJX has no
   cylinder-box one with more than one contact), and the plane-box one keeps the fingers' margin (edit 1).
   Measured with the earlier prism puck (200 MJX episodes on 2 devices, 1,000 C, same seeds; table box ->
   plane for the puck): MJX vs C grip after 20 steps 0.73 -> 0.07 mm; demonstrator success C 0.242 ->
   0.249, MJX 0.185 -> 0.190. The price: the plane has no edge, so a puck pushed off the table (past x
   1.95 m or over a side) slides on instead of falling, and the fingers cannot pass below the table's top
   beyond its edge. Every goal is on the table (goal x 1.11-1.71 m), so such an episode fails either way
   unless the demonstrator pushes the puck back, which the real table rules out; not counted. The floor
   collides with nothing in Slide (the puck cannot reach it).

Both physics backends (MJX and MuJoCo C) step this same model: before contact they agree to 1e-15 m in
float64, and as the envs run on CPU (float64 physics, float32 state between steps) to the last float32 bit
over 20 steps; with MJX's physics in float32 to 1e-6 m unless a finger rests on its joint stop (docs/fetch.md).
The full gymnasium model is the oracle of the parity tests.
"""

from __future__ import annotations

import dataclasses
import functools
import os

import mujoco

# collision bits: object 1, fingers 2, table 4, floor 8 (see edit 3)
_BITS = {
    "object0": (1, 2 | 4 | 8),
    "robot0:r_gripper_finger_link": (2, 1 | 4),
    "robot0:l_gripper_finger_link": (2, 1 | 4),
    "table0": (4, 1 | 2),
    "floor0": (8, 1),
}
FINGER_BIT = _BITS["robot0:r_gripper_finger_link"][0]
PLANE_BITS = (16, 32)  # Slide: the puck's extra contype bit and the table-top plane's (edit 7)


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


def _table_top_plane(spec: mujoco.MjSpec, finger_margin: float) -> None:
    """Edits 1 and 7 (Slide): the puck and the fingers meet an invisible plane at the table's top instead of
    the table box, which collides with nothing; the fingers keep gymnasium's margin."""
    puck, table = spec.geom("object0"), spec.geom("table0")
    fingers = [spec.geom(name) for name in _BITS if "finger" in name]
    for finger in fingers:
        finger.margin = finger_margin
    puck.contype, puck.conaffinity = _BITS["object0"][0] | PLANE_BITS[0], FINGER_BIT | PLANE_BITS[1]
    table.contype = table.conaffinity = 0
    spec.geom("floor0").contype, spec.geom("floor0").conaffinity = 0, 0
    plane = spec.worldbody.add_geom()
    plane.name, plane.type = "table0_top", mujoco.mjtGeom.mjGEOM_PLANE
    top = spec.body("table0").pos[2] + table.pos[2] + table.size[2]
    plane.pos = [spec.body("table0").pos[0], spec.body("table0").pos[1], top]
    plane.size = [float(table.size[0]), float(table.size[1]), 0.05]  # drawing only: a plane collides everywhere
    plane.friction, plane.solref, plane.solimp, plane.condim = table.friction, table.solref, table.solimp, table.condim
    plane.margin = plane.gap = 0.0
    plane.rgba, plane.group = [0.0, 0.0, 0.0, 0.0], 3
    plane.contype, plane.conaffinity = PLANE_BITS[1], PLANE_BITS[0] | FINGER_BIT


def build_spec(task: TaskSpec) -> mujoco.MjSpec:
    """gymnasium's XML for `task` with the edits of this module's docstring applied (not yet compiled)."""
    spec = mujoco.MjSpec.from_file(os.path.join(assets_dir(), task.xml))
    finger_margin = float(spec.geom("robot0:r_gripper_finger_link").margin)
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
        _table_top_plane(spec, finger_margin)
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
