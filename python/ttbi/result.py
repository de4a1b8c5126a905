"""Results of one passage: recorded histories, labelled accessors, the summary contract, and
result files (netCDF via xarray, CSV via pandas)."""
from __future__ import annotations

import json
import os
import tempfile
from typing import Dict, List

import numpy as np

from .model import Case, MovingForce


class BridgeResponse:
    """Deck response at the recorded sections (x in m from the first deck's start)."""

    def __init__(self, sections_m, disp, vel, acc, moment, shear):
        self.sections_m = np.asarray(sections_m)
        self._d, self._v, self._a, self._m, self._s = disp, vel, acc, moment, shear

    def _col(self, x: float) -> int:
        k = np.flatnonzero(np.abs(self.sections_m - x) < 1e-6)
        if k.size == 0:
            raise KeyError(f"x = {x} m is not a recorded deck section; recorded: {', '.join(f'{s:g}' for s in self.sections_m)} "
                           "(add it to output.sections_m)")
        return int(k[0])

    def displacement(self, x: float) -> np.ndarray:
        """Vertical deck displacement (m, upward positive) at section x, shape (n_t,)."""
        return self._d[:, self._col(x)]

    def velocity(self, x: float) -> np.ndarray:
        """Vertical deck velocity (m/s) at section x."""
        return self._v[:, self._col(x)]

    def acceleration(self, x: float) -> np.ndarray:
        """Vertical deck acceleration (m/s²) at section x."""
        return self._a[:, self._col(x)]

    def bending_moment(self, x: float) -> np.ndarray:
        """Bending moment EI w'' (N m, sagging positive) at section x."""
        return self._m[:, self._col(x)]

    def shear_force(self, x: float) -> np.ndarray:
        """dM/dx = EI w''' (N) at section x (from the Hermite field; element-wise constant)."""
        return self._s[:, self._col(x)]


class VehicleResponse:
    """Vehicle DOF histories: displacement (m or rad), velocity, acceleration, shape (n_t, n_dof)."""

    def __init__(self, names, disp, vel, acc, body_dofs):
        self.dof_names: List[str] = list(names)
        self.displacement = disp
        self.velocity = vel
        self.acceleration = acc
        self.body_dofs = list(body_dofs)

    def dof(self, name: str) -> int:
        try:
            return self.dof_names.index(name)
        except ValueError:
            raise KeyError(f"unknown vehicle DOF {name!r}; known: {', '.join(self.dof_names)}") from None

    @property
    def body_acceleration(self) -> np.ndarray:
        """Bounce acceleration (m/s²) of every car body / sprung mass, shape (n_t, n_bodies)."""
        return self.acceleration[:, self.body_dofs]


class Result:
    """One passage. Arrays are per recorded time step (``t``, s)."""

    def __init__(self, case: Case, raw: Dict, wall_time_s: float):
        self.case = case
        self.wall_time_s = wall_time_s
        self.info = dict(raw["info"])
        self.t: np.ndarray = raw["t"]
        self.contact_force: np.ndarray = raw["contact_force"]
        self.wheel_x: np.ndarray = raw["wheel_x"]
        self.rail_displacement: np.ndarray = raw["rail_displacement"]
        self.irregularity: np.ndarray = raw["irregularity"]
        self.wheel_offsets_m: np.ndarray = raw["wheel_offsets"]
        self.static_contact_force: np.ndarray = raw["static_contact_force"]
        self.bridge = BridgeResponse(raw["section_x"], raw["section_displacement"], raw["section_velocity"],
                                     raw["section_acceleration"], raw["section_moment"], raw["section_shear"])
        self.vehicle = VehicleResponse(raw["vehicle_dof_names"], raw["vehicle_displacement"], raw["vehicle_velocity"],
                                       raw["vehicle_acceleration"], raw["body_dofs"])
        # The irregularity samples the run used (empty for a smooth track): x (m), r (m).
        self.profile_x_m: np.ndarray = np.asarray(raw.get("profile_x", np.zeros(0)))
        self.profile_r_m: np.ndarray = np.asarray(raw.get("profile_r", np.zeros(0)))
        self.full_displacement = raw.get("full_displacement")
        self.full_velocity = raw.get("full_velocity")
        inter = []
        for v in case.train.resolved_vehicles:
            inter += [not isinstance(v, MovingForce)] * len(v.axle_offsets_m)
        self.interacting = np.asarray(inter, dtype=bool)

    @property
    def n_dof(self) -> int:
        return int(self.info["n_dof"])

    @property
    def n_steps(self) -> int:
        return int(self.info["n_steps"])

    @property
    def loss_of_contact(self) -> np.ndarray:
        """(n_t, n_wheelsets) True where an interacting wheelset has no contact (force exactly 0)."""
        return (self.contact_force <= 0.0) & self.interacting[None, :]

    def summary(self) -> dict:
        """The summary.json contract of DESIGN §4 (keys may be added, never renamed)."""
        c = self.case
        spans = []
        for i, (x0, L) in enumerate(zip(c.bridge.span_starts_m, c.bridge.spans_m)):
            xm = x0 + L / 2
            d = self.bridge.displacement(xm)
            a = self.bridge.acceleration(xm)
            spans.append(dict(index=i, x_start_m=float(x0), length_m=float(L),
                              midspan_max_deflection_m=float(max(0.0, -d.min())),
                              midspan_max_abs_acceleration_mps2=float(np.abs(a).max())))
        f = self.contact_force[:, self.interacting] if self.interacting.any() else self.contact_force
        lost_any = self.loss_of_contact.any(axis=1)
        dt_rec = c.solver.dt_s * c.solver.record_every
        body = self.vehicle.body_acceleration
        from .checks import evaluate as evaluate_checks  # design checks, each with its clause (ttbi.checks)
        return {
            "checks": evaluate_checks(self),
            "speed_kmh": float(c.train.speed_kmh),
            "dt_s": float(c.solver.dt_s),
            "n_steps": self.n_steps,
            "n_dof": self.n_dof,
            "wall_time_s": float(self.wall_time_s),
            "spans": spans,
            "contact": {
                "max_force_N": float(f.max()),
                "min_force_N": float(f.min()),
                "loss_of_contact": bool(lost_any.any()),
                "loss_time_s": float(lost_any[1:].sum() * dt_rec),
            },
            "vehicles": {
                "max_abs_body_acceleration_mps2": float(np.abs(body).max()) if body.size else 0.0,
            },
        }

    # ------------------------------------------------------------------ files
    def to_xarray(self):
        """The recorded histories as a labelled ``xarray.Dataset`` (SI units in attributes)."""
        import xarray as xr
        from . import __version__
        from .config import case_to_toml
        v = lambda dims, data, units, long: (dims, np.asarray(data), {"units": units, "long_name": long})
        ds = xr.Dataset(
            {
                "contact_force": v(("time", "wheelset"), self.contact_force, "N", "wheel-rail contact force, compression positive"),
                "wheel_x": v(("time", "wheelset"), self.wheel_x, "m", "wheelset position from the first deck's start"),
                "rail_displacement": v(("time", "wheelset"), self.rail_displacement, "m", "running-surface displacement under the wheelset, up positive"),
                "irregularity_under_wheel": v(("time", "wheelset"), self.irregularity, "m", "irregularity under the wheelset, up positive"),
                "deck_displacement": v(("time", "section"), self.bridge._d, "m", "deck vertical displacement, up positive"),
                "deck_velocity": v(("time", "section"), self.bridge._v, "m/s", "deck vertical velocity"),
                "deck_acceleration": v(("time", "section"), self.bridge._a, "m/s2", "deck vertical acceleration"),
                "bending_moment": v(("time", "section"), self.bridge._m, "N m", "deck bending moment, sagging positive"),
                "shear_force": v(("time", "section"), self.bridge._s, "N", "deck shear force dM/dx"),
                "vehicle_displacement": v(("time", "vehicle_dof"), self.vehicle.displacement, "m or rad", "vehicle DOF displacement, up / nose-up positive"),
                "vehicle_velocity": v(("time", "vehicle_dof"), self.vehicle.velocity, "m/s or rad/s", "vehicle DOF velocity"),
                "vehicle_acceleration": v(("time", "vehicle_dof"), self.vehicle.acceleration, "m/s2 or rad/s2", "vehicle DOF acceleration"),
                "static_contact_force": v(("wheelset",), self.static_contact_force, "N", "contact force of the static initial state"),
                "interacting": v(("wheelset",), self.interacting.astype(np.int8), "1", "1 = wheelset in contact, 0 = moving force"),
                "profile_r": v(("profile_sample",), self.profile_r_m, "m", "irregularity samples used by the run"),
                "profile_x": v(("profile_sample",), self.profile_x_m, "m", "positions of the irregularity samples"),
            },
            coords={
                "time": ("time", self.t, {"units": "s", "long_name": "time"}),
                "wheelset": ("wheelset", np.arange(self.contact_force.shape[1])),
                "wheel_offset": ("wheelset", self.wheel_offsets_m, {"units": "m", "long_name": "offset behind the front axle"}),
                "section": ("section", self.bridge.sections_m, {"units": "m", "long_name": "deck section x from the first deck's start"}),
                "vehicle_dof": ("vehicle_dof", np.array(self.vehicle.dof_names, dtype=object)),
                "body_dof": ("body", np.asarray(self.vehicle.body_dofs, dtype=np.int32)),
            },
            attrs={
                "title": "ttbi train-track-bridge interaction result",
                "ttbi_version": __version__,
                "case_toml": case_to_toml(self.case),
                "summary_json": json.dumps(self.summary()),
                "info_json": json.dumps(self.info),
                "wall_time_s": float(self.wall_time_s),
            },
        )
        return ds

    def to_netcdf(self, path) -> None:
        """Write a netCDF file (via xarray, netCDF3 format; written to a temporary file, then
        renamed, so an existing file is never left half-written). ``ttbi.load_result`` reads it."""
        path = os.fspath(path)
        d = os.path.dirname(os.path.abspath(path))
        os.makedirs(d, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".nc", dir=d)
        os.close(fd)
        try:
            self.to_xarray().to_netcdf(tmp, engine="scipy", format="NETCDF3_64BIT")
            from .io import publish
            publish(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    @classmethod
    def from_xarray(cls, ds) -> "Result":
        from .config import case_from_toml
        case = case_from_toml(ds.attrs["case_toml"])
        g = lambda name: np.asarray(ds[name].values)
        raw = {
            "info": json.loads(ds.attrs["info_json"]), "t": g("time"), "contact_force": g("contact_force"), "wheel_x": g("wheel_x"),
            "rail_displacement": g("rail_displacement"), "irregularity": g("irregularity_under_wheel"),
            "wheel_offsets": g("wheel_offset"), "static_contact_force": g("static_contact_force"),
            "section_x": g("section"), "section_displacement": g("deck_displacement"), "section_velocity": g("deck_velocity"),
            "section_acceleration": g("deck_acceleration"), "section_moment": g("bending_moment"), "section_shear": g("shear_force"),
            "vehicle_dof_names": [str(x) for x in ds["vehicle_dof"].values], "vehicle_displacement": g("vehicle_displacement"),
            "vehicle_velocity": g("vehicle_velocity"), "vehicle_acceleration": g("vehicle_acceleration"),
            "body_dofs": [int(b) for b in ds["body_dof"].values], "profile_x": g("profile_x"), "profile_r": g("profile_r"),
        }
        return cls(case=case, raw=raw, wall_time_s=float(ds.attrs.get("wall_time_s", 0.0)))

    def to_dataframe(self):
        """The recorded histories as a ``pandas.DataFrame`` indexed by time (s), one column per
        quantity, units in the column names — for spreadsheets."""
        import pandas as pd
        cols = {}
        for k, x in enumerate(self.bridge.sections_m):
            cols[f"deck_displacement_m@x={x:g}m"] = self.bridge._d[:, k]
            cols[f"deck_acceleration_mps2@x={x:g}m"] = self.bridge._a[:, k]
            cols[f"bending_moment_Nm@x={x:g}m"] = self.bridge._m[:, k]
        for w in range(self.contact_force.shape[1]):
            cols[f"contact_force_N[wheelset {w}]"] = self.contact_force[:, w]
        for w in range(self.contact_force.shape[1]):
            cols[f"wheel_x_m[wheelset {w}]"] = self.wheel_x[:, w]
        for k, name in enumerate(self.vehicle.dof_names):
            unit = "rad" if "pitch" in name else "m"
            cols[f"{name}_{unit}"] = self.vehicle.displacement[:, k]
            cols[f"{name}_acceleration_{unit}ps2"] = self.vehicle.acceleration[:, k]
        df = pd.DataFrame(cols, index=pd.Index(self.t, name="time_s"))
        return df

    def to_csv(self, path) -> None:
        from .io import atomic_write_bytes
        atomic_write_bytes(os.fspath(path), self.to_dataframe().to_csv().encode("utf-8"))


def load_result(path) -> Result:
    """Read a result written by ``Result.to_netcdf``."""
    import xarray as xr
    with xr.open_dataset(os.fspath(path), engine="scipy") as ds:
        ds.load()
        return Result.from_xarray(ds)
