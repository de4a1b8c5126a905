"""Write the benchmark cases as resolved core specs (JSON), so `cargo bench` needs no Python.

    python benches/make_fixtures.py

Cases (BENCHMARKS.md): the seed case at 35 and 80 km/h, ballasted, FRA class 6 (seed 1,
sampled at 0.1 m), Hertz contact; a viaduct of 10 simply supported 30 m decks with an 8-car
train at 300 km/h; the seed train on 1, 2 and 4 decks (track-length scaling); and the FE
cross-check passage of ``ttbi assess`` of the seed at 80 km/h (moving forces, modal damping).
"""
import json
import os

import ttbi

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fixtures")
FRA6 = ttbi.Irregularity(type="fra", fra_class=6, seed=1, dx_m=0.1)


def cases():
    seed = ttbi.Case(irregularity=FRA6)
    yield "seed_35", seed.with_speed_kmh(35.0)
    yield "seed_80", seed.with_speed_kmh(80.0)
    yield "viaduct_10x30_8cars_300", ttbi.Case(train=ttbi.Train(cars=8, speed_kmh=300.0), bridge=ttbi.Bridge(spans_m=(30.0,) * 10),
                                               irregularity=FRA6)
    for n in (1, 2, 4):
        yield f"scaling_{n}_decks", ttbi.Case(bridge=ttbi.Bridge(spans_m=(30.0,) * n), irregularity=FRA6).with_speed_kmh(80.0)
    for n in (2, 8):  # with seed_80 (4 cars): scaling in the number of cars
        yield f"scaling_{n}_cars", ttbi.Case(train=ttbi.Train(cars=n), irregularity=FRA6).with_speed_kmh(80.0)


def assessment_fe_case(line_speed_kmh=80.0):
    """The FE cross-check passage of ``ttbi assess`` of the seed (moving forces, the deck damped
    modally up to the cut-off: C with a low-rank part), the case the assessment runs."""
    import tempfile

    import ttbi.fe.ensemble as ensemble
    seen, prepare = [], ensemble.prepare
    ensemble.prepare = lambda case, **kw: seen.append(case) or prepare(case, **kw)
    try:
        with tempfile.TemporaryDirectory() as out:
            ttbi.assess(ttbi.Case(), line_speed_kmh, figures=False, interaction=False, out=out)
    finally:
        ensemble.prepare = prepare
    return seen[-1]


def main():
    os.makedirs(HERE, exist_ok=True)
    for name, case in [*cases(), ("assess_fe_80", assessment_fe_case())]:
        spec = ttbi.build_spec(case)
        spec["irregularity"]["x_m"] = [round(x, 6) for x in spec["irregularity"]["x_m"]]
        spec["irregularity"]["r_m"] = [float(f"{r:.9e}") for r in spec["irregularity"]["r_m"]]
        path = os.path.join(HERE, f"{name}.json")
        with open(path, "w") as fh:
            json.dump(spec, fh, separators=(",", ":"))
        print(f"{path}: {os.path.getsize(path) / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
