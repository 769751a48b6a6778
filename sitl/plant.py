"""The SITL plant: ReefGlider's 6-DOF dynamics, pistons and environment, as a pure step function.

`Plant(model, config).step(state, piston_targets_mm, hold, dt_s) -> state` is deterministic and
keeps no state of its own: everything that changes lives in the frozen `PlantState`. Noise
belongs to the sensors (sitl.sensors), which the MCU side (sitl.simulated_mcu) applies.

The physics (docs/sitl-plant.md has the numbers for the default vehicle):
    * sitl.dynamics: Fossen's 6-DOF equations with M_RB (CoM offset), M_A, C_RB, C_A, linear
      and quadratic damping, a uniform current, RK4.
    * sitl.hydrodynamics: added mass, damping and the plate's lift and drag, from the parts.
    * sitl.restoring: gravity and buoyancy from `autopilot.model.hydrostatics`, at the true
      attitude and depth (partly out of the water near the surface).
    * sitl.pistons: the RC board's loop, load-dependent speed, deadband, backlash, stops, energy.
    * a tank floor (a spring-damper under the corners of the parts) at `floor_depth_m`.

The plant may differ from the model the controller uses: `Perturbation` scales the mass, the
displaced volumes, the drag, the added mass, the pistons' speed and the sensors' noise by
percentages, and moves the centres of mass and buoyancy and each piston's zero by millimetres
(sitl.perturb names them for `--perturb` and the campaigns).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from autopilot.model.hydrostatics import (
    FRESH_WATER_KG_M3,
    GRAVITY_M_S2,
    down_in_body,
    restoring_wrench,
)
from autopilot.model.mass import centre_of_mass_m, inertia_about_com_kg_m2, total_mass_kg
from autopilot.model.vehicle import Part, PistonSpec, VehicleModel
from sitl.dynamics import FloorContact, RigidBody, rigid_body_mass_matrix
from sitl.hydrodynamics import HydroCoefficients, hydro_coefficients, linear_damping, part_corners_m
from sitl.pistons import PistonState, resting_piston, step_piston
from sitl.restoring import Restoring

FloatArray = npt.NDArray[np.float64]
Six = tuple[float, float, float, float, float, float]
Four = tuple[float, float, float, float]

STIFFNESS_STROKE_MM = 50.0
"""Strokes at which the roll and pitch stiffness for the linear damping is read (mm)."""


@dataclass(frozen=True, slots=True)
class Perturbation:
    """How the plant differs from the vehicle model (0 = the same).

    Attributes:
        mass_pct: every part's and piston's mass (%).
        volume_pct: every displaced volume (parts scaled in all three dimensions, the piston
            bores in diameter, so centres and strokes stay) (%).
        drag_pct: every damping and drag coefficient, the plate's included (%).
        added_mass_pct: every added-mass term (%).
        com_x_mm, com_y_mm, com_z_mm: the centre of mass moved, body FRD (mm): gravity acts
            there and the rigid body's inertia is about it.
        cob_x_mm, cob_y_mm, cob_z_mm: the centre of buoyancy moved, body FRD (mm): the buoyant
            force (whatever part of the vehicle is under water) acts that far from where the
            shapes put it.
        piston_rate_pct: the actuators' speed, loaded and unloaded (%).
        offset_fl_mm, offset_bl_mm, offset_br_mm, offset_fr_mm: each piston's zero: the rod
            displaces water as if it were this much further out than its potentiometer (and
            the RC board, and the MCU's report) says (mm).
        sensor_noise_pct: the standard deviation of every sensor's white noise (%).
    """

    mass_pct: float = 0.0
    volume_pct: float = 0.0
    drag_pct: float = 0.0
    added_mass_pct: float = 0.0
    com_x_mm: float = 0.0
    com_y_mm: float = 0.0
    com_z_mm: float = 0.0
    cob_x_mm: float = 0.0
    cob_y_mm: float = 0.0
    cob_z_mm: float = 0.0
    piston_rate_pct: float = 0.0
    offset_fl_mm: float = 0.0
    offset_bl_mm: float = 0.0
    offset_br_mm: float = 0.0
    offset_fr_mm: float = 0.0
    sensor_noise_pct: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"perturbation {f.name} must be finite, got {value}")
            if f.name.endswith("_pct") and value <= -100.0:
                raise ValueError(f"perturbation {f.name} must be above -100 %, got {value}")

    @property
    def com_offset_m(self) -> tuple[float, float, float]:
        """The centre of mass's move (m)."""
        return (self.com_x_mm / 1e3, self.com_y_mm / 1e3, self.com_z_mm / 1e3)

    @property
    def cob_offset_m(self) -> tuple[float, float, float]:
        """The centre of buoyancy's move (m)."""
        return (self.cob_x_mm / 1e3, self.cob_y_mm / 1e3, self.cob_z_mm / 1e3)

    @property
    def piston_offsets_mm(self) -> Four:
        """Each piston's zero offset (mm), FL BL BR FR."""
        return (self.offset_fl_mm, self.offset_bl_mm, self.offset_br_mm, self.offset_fr_mm)



@dataclass(frozen=True, slots=True)
class PlantConfig:
    """The plant's environment and its perturbation.

    Attributes:
        water_density_kg_m3: 997 fresh, 1025 salt, or any density (kg/m^3).
        current_ned_m_s: a uniform, constant water current, NED (m/s).
        floor_depth_m: the tank floor (m), None for open water.
        perturbation: how the plant differs from the model.
        atmosphere_pa: air pressure at the surface (Pa).
        substeps: RK4 steps per `step` call (1 is enough for the 20 ms tick; see sitl.dynamics).
    """

    water_density_kg_m3: float = FRESH_WATER_KG_M3
    current_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    floor_depth_m: float | None = 3.0
    perturbation: Perturbation = Perturbation()
    atmosphere_pa: float = 101325.0
    substeps: int = 1


@dataclass(frozen=True, slots=True)
class PlantState:
    """The plant's true state.

    Attributes:
        t_s: simulated time (s).
        eta: (north_m, east_m, depth_m, roll_rad, pitch_rad, yaw_rad), NED and Euler zyx, of
            the body origin (the centre of the flat plate).
        nu: (u, v, w) in m/s and (p, q, r) in rad/s, body frame FRD.
        pistons: the four pistons, FL BL BR FR.
    """

    t_s: float
    eta: Six
    nu: Six
    pistons: tuple[PistonState, PistonState, PistonState, PistonState]

    @property
    def depth_m(self) -> float:
        """Depth of the body origin (m), positive down."""
        return self.eta[2]

    @property
    def piston_positions_mm(self) -> Four:
        """Rod extensions (mm), FL BL BR FR."""
        a, b, c, d = self.pistons
        return (a.position_mm, b.position_mm, c.position_mm, d.position_mm)


class Plant:
    """The plant for one vehicle in one environment. Immutable after construction."""

    def __init__(self, model: VehicleModel, config: PlantConfig) -> None:
        """Work out the plant's coefficients from the (perturbed) model.

        Args:
            model: the vehicle, as the controller also knows it.
            config: environment and perturbation.

        Raises:
            ValueError: a non-positive density, floor depth or atmosphere, a non-finite
                current, substeps < 1, or a perturbation of -100 % or less.
        """
        if not config.water_density_kg_m3 > 0.0:
            raise ValueError(f"water density must be positive, got {config.water_density_kg_m3}")
        if config.substeps < 1:
            raise ValueError(f"substeps must be at least 1, got {config.substeps}")
        if config.floor_depth_m is not None and not config.floor_depth_m > 0.0:
            raise ValueError(f"floor depth must be positive or None, got {config.floor_depth_m}")
        if not (config.atmosphere_pa > 0.0 and all(math.isfinite(c)
                                                   for c in config.current_ned_m_s)):
            raise ValueError("atmosphere must be positive and the current finite, got "
                             f"{config.atmosphere_pa} Pa and {config.current_ned_m_s} m/s")
        self.config = config
        self.model = perturbed_model(model, config.perturbation)
        rho = config.water_density_kg_m3
        self.rho_kg_m3 = rho
        pert = config.perturbation
        self.restoring = Restoring(self.model, rho, com_offset_m=pert.com_offset_m,
                                   cob_offset_m=pert.cob_offset_m)
        self._offsets_mm = pert.piston_offsets_mm
        self._offset = any(o != 0.0 for o in self._offsets_mm)
        self.coefficients: HydroCoefficients = hydro_coefficients(
            self.model,
            rho,
            added_mass_scale=1.0 + pert.added_mass_pct / 100.0,
            drag_scale=1.0 + pert.drag_pct / 100.0,
        )
        self.rigid_mass = rigid_body_mass_matrix(
            total_mass_kg(self.model),
            centre_of_mass_m(self.model) + np.asarray(pert.com_offset_m),
            inertia_about_com_kg_m2(self.model),
        )
        self.rigid_mass.setflags(write=False)
        self.mass_matrix = np.asarray(self.rigid_mass + self.coefficients.added_mass)
        self.mass_matrix.setflags(write=False)
        self.hydrostatic_stiffness = _roll_pitch_stiffness(self.model, rho)
        self.linear_damping = linear_damping(
            np.diag(self.mass_matrix).copy(),
            self.hydrostatic_stiffness,
            1.0 + pert.drag_pct / 100.0,
        )
        floor = None if config.floor_depth_m is None else FloorContact(config.floor_depth_m)
        self._contact_m = _contact_points(self.model)
        self._contact_m.setflags(write=False)
        self._body = RigidBody(
            rigid_mass=self.rigid_mass,
            added_mass=self.coefficients.added_mass,
            linear_damping=self.linear_damping,
            quadratic_damping=self.coefficients.quadratic_damping,
            plate=self.coefficients.plate,
            restoring=self.restoring,
            current_ned_m_s=config.current_ned_m_s,
            contact_points_m=self._contact_m,
            floor=floor,
        )
        self._piston_load = tuple(
            (rho * GRAVITY_M_S2 * p.area_m2, p.root_m, p.direction) for p in self.model.pistons
        )

    def initial_state(
        self,
        start_depth_m: float | None = None,
        pistons_mm: Sequence[float] = (50.0, 50.0, 50.0, 50.0),
        attitude_deg: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> PlantState:
        """A state at rest.

        Args:
            start_depth_m: depth of the body origin (m); None: floating at rest at the surface,
                at the depth, roll and pitch where gravity and buoyancy balance (a vehicle too
                heavy to float starts just under the surface, and sinks).
            pistons_mm: rod extensions (mm), FL BL BR FR.
            attitude_deg: (roll, pitch, yaw) in degrees; with start_depth_m None, roll and
                pitch are the first guess of the floating equilibrium.

        Returns:
            The state at t = 0 with no velocity.

        Raises:
            ValueError: not four pistons, or a non-finite number.
        """
        strokes = _four(pistons_mm, "pistons_mm")
        roll, pitch, yaw = (math.radians(a) for a in _three(attitude_deg, "attitude_deg"))
        if start_depth_m is None:
            depth, roll, pitch = self._floating(self._displacing(strokes), roll, pitch)
        elif not math.isfinite(start_depth_m):
            raise ValueError(f"start depth must be finite, got {start_depth_m}")
        else:
            depth = float(start_depth_m)
        eta: Six = (0.0, 0.0, depth, roll, pitch, yaw)
        loads = self._loads(depth, roll, pitch, strokes)
        pistons = tuple(
            resting_piston(spec, self.model.actuator, s, load)
            for spec, s, load in zip(self.model.pistons, strokes, loads, strict=True)
        )
        return PlantState(0.0, eta, (0.0,) * 6, pistons)  # type: ignore[arg-type]

    def step(
        self, state: PlantState, piston_targets_mm: Sequence[float], hold: bool, dt_s: float
    ) -> PlantState:
        """Advance the plant by dt_s.

        The pistons move first over the step (their loop runs at the board's own rate); the
        rigid body then integrates with each piston at the mean of its old and new position.

        Args:
            state: the plant now.
            piston_targets_mm: commanded extensions (mm), FL BL BR FR; clamped to the stroke.
            hold: stop the piston motors where they are.
            dt_s: the step (s), > 0.

        Returns:
            The plant dt_s later.

        Raises:
            ValueError: not four finite targets, or a non-positive dt_s.
        """
        targets = _four(piston_targets_mm, "piston_targets_mm")
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be positive, got {dt_s}")
        eta0 = state.eta
        p0, p1, p2, p3 = state.pistons
        old = (p0.position_mm, p1.position_mm, p2.position_mm, p3.position_mm)
        load0, load1, load2, load3 = self._loads(eta0[2], eta0[3], eta0[4], old)
        actuator = self.model.actuator
        s0, s1, s2, s3 = self.model.pistons
        new_pistons = (
            step_piston(p0, s0, actuator, targets[0], hold, load0, dt_s),
            step_piston(p1, s1, actuator, targets[1], hold, load1, dt_s),
            step_piston(p2, s2, actuator, targets[2], hold, load2, dt_s),
            step_piston(p3, s3, actuator, targets[3], hold, load3, dt_s),
        )
        strokes: Four = (
            0.5 * (old[0] + new_pistons[0].position_mm),
            0.5 * (old[1] + new_pistons[1].position_mm),
            0.5 * (old[2] + new_pistons[2].position_mm),
            0.5 * (old[3] + new_pistons[3].position_mm),
        )
        if self._offset:
            strokes = self._displacing(strokes)
        x = self._body.step((*eta0, *state.nu), strokes, dt_s, self.config.substeps)
        roll, yaw = x[3], x[5]
        if not -math.pi <= roll < math.pi:
            roll = _wrap(roll)
        if not -math.pi <= yaw < math.pi:
            yaw = _wrap(yaw)
        return PlantState(
            state.t_s + dt_s,
            (x[0], x[1], x[2], roll, x[4], yaw),
            (x[6], x[7], x[8], x[9], x[10], x[11]),
            new_pistons,
        )

    def kinetic_energy_j(self, state: PlantState) -> float:
        """1/2 nu^T (M_RB + M_A) nu (J), the added mass's share included."""
        return self._body.kinetic_energy_j(state.nu)

    def restoring_at(self, state: PlantState) -> FloatArray:
        """The model's restoring wrench at the state's true attitude, depth and strokes.

        Returns:
            [X, Y, Z, K, M, N] on the vehicle, body frame (N, N m), shape (6,).
        """
        _, _, depth, roll, pitch, _ = state.eta
        w = self.restoring.near_surface(self._displacing(state.piston_positions_mm), roll,
                                        pitch, depth)
        return np.asarray(w)

    def _displacing(self, strokes_mm: Sequence[float]) -> Four:
        """Where the rods displace water (mm): the strokes plus each piston's zero offset."""
        o = self._offsets_mm
        return (strokes_mm[0] + o[0], strokes_mm[1] + o[1], strokes_mm[2] + o[2],
                strokes_mm[3] + o[3])

    def _loads(self, depth: float, roll: float, pitch: float, strokes: Sequence[float]) -> Four:
        """Water load on each piston (N): gauge pressure at its centre times its area."""
        if self._offset:
            strokes = self._displacing(strokes)
        cp = math.cos(pitch)
        dx, dy, dz = -math.sin(pitch), cp * math.sin(roll), cp * math.cos(roll)
        loads = [0.0, 0.0, 0.0, 0.0]
        for index, (factor, root, direction) in enumerate(self._piston_load):
            half_m = strokes[index] / 2000.0
            z = (depth + dx * (root[0] + direction[0] * half_m)
                 + dy * (root[1] + direction[1] * half_m) + dz * (root[2] + direction[2] * half_m))
            if z > 0.0:
                loads[index] = factor * z
        return (loads[0], loads[1], loads[2], loads[3])

    def fully_submerged(self, state: PlantState) -> bool:
        """Whether the whole vehicle is under the water: the highest of its parts' corners and
        of its pistons at full stroke (the points the dynamics test against the surface) below
        it. Until then part of it is out, and its attitude is the floating one."""
        _, _, depth, roll, pitch, _ = state.eta
        return depth + float(np.min(self._contact_m @ down_in_body(roll, pitch))) > 0.0

    def floating_depth_m(self, pistons_mm: Sequence[float]) -> float:
        """Depth of the body origin (m) where the vehicle floats at rest with these strokes
        (mm, FL BL BR FR); just under the surface if it is too heavy to float."""
        strokes = _four(pistons_mm, "pistons_mm")
        return self._floating(self._displacing(strokes), 0.0, 0.0)[0]

    def _floating(self, strokes: Four, roll: float, pitch: float) -> tuple[float, float, float]:
        """Depth, roll and pitch (m, rad) where the vehicle floats at rest."""
        top = -float(np.min(self._contact_m @ np.array([0.0, 0.0, 1.0])))
        for _ in range(8):
            depth = self._float_depth(strokes, roll, pitch, top)
            roll, pitch = self._float_attitude(strokes, depth, roll, pitch)
        return self._float_depth(strokes, roll, pitch, top), roll, pitch

    def _float_depth(self, strokes: Four, roll: float, pitch: float, top: float) -> float:
        """The shallowest depth at which the vertical force vanishes (bisection, m)."""
        def heave(depth: float) -> float:
            w = self.restoring.near_surface(strokes, roll, pitch, depth)
            d = (-math.sin(pitch), math.cos(pitch) * math.sin(roll),
                 math.cos(pitch) * math.cos(roll))
            return float(np.dot(w[0:3], d))

        high = top + 1.0  # surely submerged
        if heave(high) >= 0.0:
            return top  # does not float: start just under the surface
        low = -top - 1.0  # surely out of the water
        for _ in range(60):
            mid = 0.5 * (low + high)
            if heave(mid) > 0.0:
                low = mid
            else:
                high = mid
        return 0.5 * (low + high)

    def _float_attitude(
        self, strokes: Four, depth: float, roll: float, pitch: float
    ) -> tuple[float, float]:
        """Newton steps on roll and pitch for zero restoring roll and pitch moments."""
        def moments(r: float, p: float) -> FloatArray:
            w = self.restoring.near_surface(strokes, r, p, depth)
            return np.asarray(w[3:5])

        step = 1e-5
        for _ in range(4):
            m0 = moments(roll, pitch)
            jac = np.column_stack([
                (moments(roll + step, pitch) - m0) / step,
                (moments(roll, pitch + step) - m0) / step,
            ])
            if abs(np.linalg.det(jac)) < 1e-12:
                break
            d_roll, d_pitch = np.linalg.solve(jac, -m0)
            roll += float(np.clip(d_roll, -0.1, 0.1))
            pitch += float(np.clip(d_pitch, -0.1, 0.1))
        return roll, pitch


def perturbed_model(model: VehicleModel, perturbation: Perturbation) -> VehicleModel:
    """The model with its masses, displaced volumes and actuator speed scaled by the
    perturbation.

    Args:
        model: the vehicle.
        perturbation: mass, volume and piston rate are used here.

    Returns:
        A new model (the same object when all three are zero).
    """
    if perturbation.piston_rate_pct != 0.0:
        rate = 1.0 + perturbation.piston_rate_pct / 100.0
        actuator = model.actuator
        model = dataclasses.replace(model, actuator=dataclasses.replace(
            actuator, speed_no_load_mm_s=actuator.speed_no_load_mm_s * rate,
            speed_at_load_mm_s=actuator.speed_at_load_mm_s * rate))
    if perturbation.mass_pct == 0.0 and perturbation.volume_pct == 0.0:
        return model
    mass = 1.0 + perturbation.mass_pct / 100.0
    volume = 1.0 + perturbation.volume_pct / 100.0
    linear = volume ** (1.0 / 3.0)

    def part(p: Part) -> Part:
        size = None if p.size_m is None else tuple(s * linear for s in p.size_m)
        return dataclasses.replace(
            p,
            mass_kg=p.mass_kg * mass,
            size_m=size,
            diameter_m=None if p.diameter_m is None else p.diameter_m * linear,
            length_m=None if p.length_m is None else p.length_m * linear,
        )

    def piston(p: PistonSpec) -> PistonSpec:
        return dataclasses.replace(p, mass_kg=p.mass_kg * mass, bore_m=p.bore_m * math.sqrt(volume))

    pistons = tuple(piston(p) for p in model.pistons)
    return dataclasses.replace(
        model,
        parts=tuple(part(p) for p in model.parts),
        pistons=(pistons[0], pistons[1], pistons[2], pistons[3]),
    )


def _roll_pitch_stiffness(model: VehicleModel, rho: float) -> tuple[float, float]:
    """-dK/droll and -dM/dpitch at level, fully submerged (N m/rad)."""
    strokes = [STIFFNESS_STROKE_MM] * 4
    step = math.radians(0.5)
    roll = restoring_wrench(model, strokes, rho, step, 0.0)[3] - restoring_wrench(
        model, strokes, rho, -step, 0.0)[3]
    pitch = restoring_wrench(model, strokes, rho, 0.0, step)[4] - restoring_wrench(
        model, strokes, rho, 0.0, -step)[4]
    return (float(-roll / (2 * step)), float(-pitch / (2 * step)))


def _contact_points(model: VehicleModel) -> FloatArray:
    """Corners of every part's bounding box and of every piston at full stroke, FRD (m)."""
    corners = [part_corners_m(part) for part in model.parts]
    for p in model.pistons:
        radius = p.bore_m / 2.0
        direction = np.asarray(p.direction)
        ends = [np.asarray(p.root_m), np.asarray(p.root_m) + direction * p.stroke_max_mm / 1000.0]
        across = [axis for axis in np.eye(3) if abs(float(axis @ direction)) < 0.5]
        for end in ends:
            for sa in (-1.0, 1.0):
                for sb in (-1.0, 1.0):
                    corners.append((end + radius * (sa * across[0] + sb * across[1]))[None, :])
    return np.vstack(corners)


def _four(values: Sequence[float], name: str) -> Four:
    if len(values) != 4:
        raise ValueError(f"{name}: need four values (FL, BL, BR, FR), got {len(values)}")
    a, b, c, d = float(values[0]), float(values[1]), float(values[2]), float(values[3])
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c) and math.isfinite(d)):
        raise ValueError(f"{name}: values must be finite, got {(a, b, c, d)}")
    return (a, b, c, d)


def _three(values: Sequence[float], name: str) -> tuple[float, float, float]:
    if len(values) != 3:
        raise ValueError(f"{name}: need three values, got {len(values)}")
    result = tuple(float(v) for v in values)
    if not all(math.isfinite(v) for v in result):
        raise ValueError(f"{name}: values must be finite, got {result}")
    return (result[0], result[1], result[2])


def _wrap(angle_rad: float) -> float:
    """An angle in [-pi, pi) (rad)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi
