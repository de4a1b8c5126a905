"""Standard figures (matplotlib, PNG). Every axis is labelled with its unit."""
from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")  # files only; no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.signal import welch  # noqa: E402

from .io import atomic_write_bytes  # noqa: E402


def _save(fig, path: str) -> str:
    import io
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


def irregularity_figure(x_m, r_m, spectrum=None, path: str = "irregularity.png", title: str = "") -> str:
    """The profile along x (mm) and its Welch PSD estimate over the target spectrum."""
    x_m, r_m = np.asarray(x_m), np.asarray(r_m)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7))
    a1.plot(x_m, r_m * 1e3, lw=0.7)
    a1.set_xlabel("x (m)")
    a1.set_ylabel("irregularity r (mm), up +")
    a1.set_title(title or "rail-surface irregularity")
    a1.grid(alpha=0.3)
    dx = float(np.median(np.diff(x_m)))
    nper = int(min(len(r_m), max(256, 2 ** int(np.log2(len(r_m) / 4)))))
    n, p = welch(r_m, fs=1.0 / dx, nperseg=nper)
    keep = n > 0
    a2.loglog(n[keep], p[keep], lw=0.8, label="Welch estimate of the profile")
    if spectrum is not None:
        lo, hi = spectrum.band_m
        nn = np.logspace(np.log10(1 / hi), np.log10(1 / lo), 200)
        a2.loglog(nn, spectrum(nn), "k--", lw=1.2, label=f"target: {spectrum.name}")
        for edge in (1 / hi, 1 / lo):
            a2.axvline(edge, color="0.6", lw=0.6)
        a2.set_ylim(bottom=spectrum(nn).min() * 1e-3)  # hide the leakage floor outside the band
    a2.set_xlabel("spatial frequency n (cycles/m)")
    a2.set_ylabel("one-sided PSD (m²/(cycle/m))")
    a2.legend()
    a2.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return _save(fig, os.fspath(path))


def _label(res) -> str:
    c = res.case
    return f"{c.train.speed_kmh:g} km/h, track {c.track.preset}, {len(c.bridge.spans_m)} span(s), contact {c.solver.contact}"


def deck_response_figure(res, path) -> str:
    """Midspan displacement (mm) and acceleration (m/s²) of every span against time (seed
    Figs. 8 and 9)."""
    b = res.case.bridge
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for x0, L in zip(b.span_starts_m, b.spans_m):
        xm = x0 + L / 2
        a1.plot(res.t, res.bridge.displacement(xm) * 1e3, lw=0.9, label=f"midspan x = {xm:g} m")
        a2.plot(res.t, res.bridge.acceleration(xm), lw=0.7, label=f"midspan x = {xm:g} m")
    a1.set_ylabel("deck displacement (mm), up +")
    a2.set_ylabel("deck acceleration (m/s²)")
    a2.set_xlabel("time (s)")
    a1.set_title(f"Deck response at midspan — {_label(res)}")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, os.fspath(path))


def contact_force_figure(res, path, against: str = "time") -> str:
    """Contact force (kN) of every wheelset against time or against the wheelset position,
    with the static wheel loads marked and the decks shaded (seed Figs. 10 and 11)."""
    fig, ax = plt.subplots(figsize=(10, 5))
    f = res.contact_force / 1e3
    n_w = f.shape[1]
    cmap = plt.get_cmap("viridis")
    for w in range(n_w):
        x = res.t if against == "time" else res.wheel_x[:, w]
        ax.plot(x, f[:, w], lw=0.6, color=cmap(w / max(1, n_w - 1)), label=f"wheelset {w + 1}" if n_w <= 8 else None)
    for q in sorted(set(np.round(res.static_contact_force / 1e3, 3))):
        ax.axhline(q, color="k", ls="--", lw=0.8)
    ax.text(0.01, 0.02, "dashed: static wheel load", transform=ax.transAxes, fontsize=8)
    if against == "position":
        for x0, L in zip(res.case.bridge.span_starts_m, res.case.bridge.spans_m):
            ax.axvspan(x0, x0 + L, color="0.9", zorder=0)
        ax.set_xlabel("wheelset position x (m), deck(s) shaded")
    else:
        ax.set_xlabel("time (s)")
    ax.set_ylabel("contact force (kN), compression +")
    ax.set_title(f"Wheel-rail contact force — {_label(res)}")
    ax.grid(alpha=0.3)
    if n_w <= 8:
        ax.legend(fontsize=7, ncol=4)
    else:
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(1, n_w))
        fig.colorbar(sm, ax=ax, label="wheelset (1 = front)")
    fig.tight_layout()
    return _save(fig, os.fspath(path))


def body_acceleration_figure(res, path) -> str:
    """Bounce acceleration (m/s²) of every car body / sprung mass against time."""
    fig, ax = plt.subplots(figsize=(9, 4.5))
    acc = res.vehicle.body_acceleration
    for k in range(acc.shape[1]):
        ax.plot(res.t, acc[:, k], lw=0.7, label=res.vehicle.dof_names[res.vehicle.body_dofs[k]])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("body acceleration (m/s²), up +")
    ax.set_title(f"Car-body acceleration — {_label(res)}")
    ax.grid(alpha=0.3)
    if acc.shape[1]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, os.fspath(path))


def model_sketch(case, path) -> str:
    """The model to scale along x (vertical layout schematic): the train at its start position
    with its axles, the track zones and their support chains, the decks and their supports."""
    from .simulate import wheel_travel_m
    from .model import MovingForce, vehicle_length_m
    b, t, s = case.bridge, case.track, case.solver
    fig, ax = plt.subplots(figsize=(12, 4))
    lo, hi = wheel_travel_m(case)
    # Decks and supports.
    for i, (x0, L) in enumerate(zip(b.span_starts_m, b.spans_m)):
        ax.add_patch(plt.Rectangle((x0, -1.6), L, 0.5, color="0.55"))
        ax.text(x0 + L / 2, -1.35, f"deck {i + 1}: {L:g} m", ha="center", va="center", fontsize=8, color="w")
    sup_x = [0.0] + list(np.cumsum(b.spans_m)) if b.continuous else [x for x0, L in zip(b.span_starts_m, b.spans_m) for x in (x0, x0 + L)]
    marker = "^" if b.support_vertical_stiffness_N_per_m is None else "v"
    ax.plot(sup_x, [-1.75] * len(sup_x), marker, color="k", ms=8, ls="none",
            label="supports (rigid)" if marker == "^" else "supports (elastic)")
    # Track zones.
    if t.preset != "none":
        ax.plot([lo, hi], [-0.55, -0.55], color="k", lw=2, label="rail")
        ax.add_patch(plt.Rectangle((lo, -1.0), 0 - lo, 0.3, color="tan", alpha=0.7))
        ax.add_patch(plt.Rectangle((b.length_m, -1.0), hi - b.length_m, 0.3, color="tan", alpha=0.7))
        ax.text(lo + 1, -0.85, "embankment: pad-sleeper-ballast-sub-ballast-ground", fontsize=7, va="center")
        chain = {"ballasted": "ballasted: pad-sleeper-ballast-sub-ballast-deck", "ballastless": "ballastless: pad-sleeper-USP-deck",
                 "ballast_mass_on_deck": "pad-sleeper-ballast-deck (+ballast mass on deck)"}[t.preset]
        ax.add_patch(plt.Rectangle((0, -1.0), b.length_m, 0.3, color="lightsteelblue", alpha=0.8))
        ax.text(b.length_m / 2, -2.0, f"on the bridge: {chain}", fontsize=7, ha="center", va="center")
    else:
        ax.plot([lo, 0], [-1.1, -1.1], color="k", lw=2, label="rigid ground")
        ax.plot([b.length_m, hi], [-1.1, -1.1], color="k", lw=2)
    # Train at its start position.
    front = -s.approach_m
    offsets, x_front = [], 0.0
    for v in case.train.resolved_vehicles:
        offsets += [x_front + o for o in v.axle_offsets_m]
        x_front += vehicle_length_m(v)
    first = min(offsets)
    x_car = 0.0
    for k, v in enumerate(case.train.resolved_vehicles):
        L = vehicle_length_m(v)
        x_start = front + first - x_car
        ax.add_patch(plt.Rectangle((x_start - max(L, 0.5), 0.1), max(L, 0.5) * 0.97, 0.8, color="C0" if not isinstance(v, MovingForce) else "C3", alpha=0.6))
        for o in v.axle_offsets_m:
            ax.plot(x_start - o, -0.3, "o", color="k", ms=4)
        x_car += L
    span = hi - lo
    ax.annotate("direction of travel", xy=(front + 0.12 * span, 1.2), xytext=(front, 1.2), arrowprops=dict(arrowstyle="->", lw=1.5), fontsize=8, va="center")
    ax.set_xlim(lo - 2, hi + 2)
    ax.set_ylim(-2.2, 1.6)
    ax.set_yticks([])
    ax.set_xlabel("x (m) from the first deck's start (vertical: schematic)")
    ax.set_title(f"Model sketch — {len(case.train.resolved_vehicles)} vehicle(s) at t = 0, {case.train.speed_kmh:g} km/h, "
                 f"track '{t.preset}', {len(b.spans_m)} deck(s){' (continuous)' if b.continuous else ''}")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return _save(fig, os.fspath(path))


def standard_figures(res, out_dir) -> list:
    """All standard figures of a run into ``out_dir``; returns the file paths."""
    out_dir = os.fspath(out_dir)
    paths = [
        deck_response_figure(res, os.path.join(out_dir, "deck_midspan.png")),
        contact_force_figure(res, os.path.join(out_dir, "contact_force_time.png"), "time"),
        contact_force_figure(res, os.path.join(out_dir, "contact_force_position.png"), "position"),
        body_acceleration_figure(res, os.path.join(out_dir, "body_acceleration.png")),
        model_sketch(res.case, os.path.join(out_dir, "model_sketch.png")),
    ]
    if res.profile_x_m.size:
        from .irregularity import target_spectrum
        spec = target_spectrum(res.case.irregularity)
        paths.append(irregularity_figure(res.profile_x_m, res.profile_r_m, spec, os.path.join(out_dir, "irregularity.png"),
                                         title=f"irregularity used by the run ({res.case.irregularity.type})"))
    return paths
from .sweep_plots import sweep_figures  # noqa: E402,F401  (study figures, seed Figs. 12-14)
