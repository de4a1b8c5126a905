//! Stepper benchmarks (issue 5): criterion timings of whole passages, then — measured in the
//! same process — the ratio to a rebuild-and-refactor-every-step baseline (TTB-2D's strategy,
//! with the same faer solver), the ratio to the limit n_steps × one solve with the stored
//! factor, steps per second and peak resident memory.
//!
//! Then the ensemble table (issue 11): lockstep ensembles of 1, 4, 8, 16, 32 seed passages at
//! 80 km/h (members differ by their irregularity: the seed-1 FRA class 6 profile shifted by
//! 37 samples per member) and of 35–80 km/h, against the same passages run one by one in this
//! process: passages per core-second (process CPU time) and the gain.
//!
//! Then the moving window's line table (issue 33): the seed train at 80 km/h over n × 30 m
//! (smooth track, one record every 100 steps), solver.window = "auto", the time per step at each
//! n and its ratio to the 4-span line's, measured in this one process; and the window's step
//! solve (window/solve.rs: its factor in two chains and the gather inside the substitution)
//! against the previous release's (AMD's order, the gather, then faer's solve), the two
//! alternately in this process over 16 and 64 spans, best of three each.
//!
//!     cargo bench --bench stepper            # full run
//!     TTBI_BENCH_ONLY=window cargo bench --bench stepper   # the moving window's line table alone
//!     cargo test --bench stepper             # smoke run (each case a few steps)
use std::time::{Duration, Instant};

use criterion::Criterion;

use _core::fe::baseline::{rebuild_step_seconds, solve_seconds};
use _core::fe::stepper::{run, run_ensemble, run_with_window, run_with_window_solved, WindowMode, WindowSolve};
use _core::{Model, ModelSpec};

const CASES: &[&str] = &[
    "seed_35",
    "seed_80",
    "viaduct_10x30_8cars_300",
    "scaling_1_decks",
    "scaling_2_decks",
    "scaling_4_decks",
    "scaling_2_cars",
    "scaling_8_cars",
];

fn load_spec(name: &str) -> ModelSpec {
    let path = format!("{}/benches/fixtures/{name}.json", env!("CARGO_MANIFEST_DIR"));
    let json =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}; run python benches/make_fixtures.py"));
    ModelSpec::from_json(&json).unwrap()
}

fn load(name: &str) -> Model {
    Model::build(load_spec(name)).unwrap()
}

/// Process CPU time (s): user + system, from /proc/self/stat (clock ticks of 10 ms).
fn cpu_s() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let t = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (t(11) + t(12)) / 100.0
}

/// The machine the figures were taken on: CPU model, L2 size per core, load average (1, 5,
/// 15 min), so that figures from different machines or loads are not compared as equals.
fn machine() -> String {
    let read = |p: &str| std::fs::read_to_string(p).unwrap_or_default();
    let cpuinfo = read("/proc/cpuinfo");
    let cpu = cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split(':').nth(1))
        .map_or("unknown CPU".to_string(), |s| s.trim().to_string());
    let l2 = read("/sys/devices/system/cpu/cpu0/cache/index2/size");
    let loadavg = read("/proc/loadavg");
    let load = loadavg.split_whitespace().take(3).collect::<Vec<_>>().join(" ");
    let l2 = if l2.trim().is_empty() { "?" } else { l2.trim() };
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("machine: {cpu}, L2 {l2} per core, {cores} cores, load average {load} (1/5/15 min)")
}

/// k members of the seed ensemble at 80 km/h (profiles shifted) or at 35–80 km/h.
fn members(k: usize, mixed: bool) -> Vec<Model> {
    let base = load_spec("seed_80");
    (0..k)
        .map(|m| {
            let mut s = base.clone();
            let r = &mut s.irregularity.r_m;
            let len = r.len();
            if len > 0 {
                r.rotate_left((37 * m) % len);
            }
            if mixed {
                s.speed_mps = (35.0 + 45.0 * if k > 1 { m as f64 / (k - 1) as f64 } else { 0.5 }) / 3.6;
            }
            Model::build(s).unwrap()
        })
        .collect()
}

fn ensemble_table(full: bool) {
    println!(
        "\n{:<22} {:>3} {:>8} {:>9} {:>11} {:>11} {:>9} {:>7}",
        "ensemble", "k", "steps", "alone s", "ensemble s", "alone p/cs", "ens p/cs", "gain"
    );
    let sizes: &[usize] = if full { &[1, 4, 8, 16, 32] } else { &[1, 4] };
    for mixed in [false, true] {
        for &k in sizes {
            let ms = members(k, mixed);
            let refs: Vec<&Model> = ms.iter().collect();
            let limit = if full { usize::MAX } else { 256 * k };
            let (mut alone, mut ens) = (f64::INFINITY, f64::INFINITY);
            for _ in 0..if full { 2 } else { 1 } {
                let t0 = cpu_s();
                for m in &ms {
                    run(m, false, &mut |s, _| s < limit / k).ok();
                }
                alone = alone.min(cpu_s() - t0);
                let t0 = cpu_s();
                run_ensemble(&refs, false, &mut |s, _| s < limit).ok();
                ens = ens.min(cpu_s() - t0);
            }
            let steps: usize = ms.iter().map(|m| m.n_steps).sum();
            let name = if mixed { "mixed 35-80 km/h" } else { "seed 80 km/h" };
            println!(
                "{:<22} {:>3} {:>8} {:>9.2} {:>11.2} {:>11.2} {:>9.2} {:>6.2}x",
                name,
                k,
                steps,
                alone,
                ens,
                k as f64 / alone,
                k as f64 / ens,
                alone / ens
            );
        }
    }
    if !full {
        println!("(smoke run: 256 steps per member; CPU time has 10 ms resolution)");
    }
}

fn peak_rss_mb() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(f64::NAN)
        / 1024.0
}

fn main() {
    let full = std::env::args().any(|a| a == "--bench");
    if std::env::var("TTBI_BENCH_ONLY").as_deref() == Ok("window") {
        println!("{}", machine());
        window_table(full);
        window_solve_table(full);
        return;
    }
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(4))
        .configure_from_args();
    // The smoke run (`cargo test`, an unoptimized build) only checks that every path runs: two
    // cases, and its timings are labelled as not being performance figures.
    let names: &[&str] = if full { CASES } else { &["seed_80", "scaling_2_cars"] };
    let models: Vec<(&str, Model)> = names.iter().map(|n| (*n, load(n))).collect();
    println!("{}", machine());
    if !full {
        println!(
            "stepper bench SMOKE RUN (debug build under `cargo test`): the timings below are not performance figures"
        );
    }
    if full {
        for (name, model) in &models {
            c.bench_function(&format!("passage/{name}"), |b| b.iter(|| run(model, false, &mut |_, _| true).unwrap()));
        }
        c.final_summary();
    }
    println!(
        "\n{:<26} {:>6} {:>7} {:>9} {:>10} {:>11} {:>11} {:>10} {:>12}",
        "case", "n_dof", "steps", "run s", "steps/s", "vs limit", "vs rebuild", "peak MB", "ns/DOF/step"
    );
    for (name, model) in &models {
        let n_steps = model.n_steps;
        let (run_s, steps) = if full {
            let mut best = f64::INFINITY;
            for _ in 0..3 {
                let t0 = Instant::now();
                run(model, false, &mut |_, _| true).unwrap();
                best = best.min(t0.elapsed().as_secs_f64());
            }
            (best, n_steps)
        } else {
            let t0 = Instant::now();
            run(model, false, &mut |s, _| s < 256).ok();
            (t0.elapsed().as_secs_f64(), 256)
        };
        let solve_s = solve_seconds(model, if full { 2000 } else { 20 });
        let base_step_s = rebuild_step_seconds(model, if full { 60 } else { 2 });
        let per_step = run_s / steps as f64;
        println!(
            "{:<26} {:>6} {:>7} {:>9.3} {:>10.0} {:>10.2}x {:>10.1}x {:>10.1} {:>12.1}",
            name,
            model.n_dof(),
            n_steps,
            per_step * n_steps as f64,
            1.0 / per_step,
            per_step / solve_s,
            base_step_s / per_step,
            peak_rss_mb(),
            per_step / model.n_dof() as f64 * 1e9
        );
    }
    if !full {
        println!("(smoke run, debug build: 256 steps per case, times extrapolated; `cargo bench --bench stepper` for the figures)");
    }
    ensemble_table(full);
    window_table(full);
    window_solve_table(full);
}

/// The window's step solve against the previous release's, in this process: each line run
/// with each alternately, three rounds, the best passage of each (one record in 100).
fn window_solve_table(full: bool) {
    println!("\nthe window's step solve: two chains and the walk against AMD's order and two passes, alternately:");
    println!("{:>6} {:>14} {:>14} {:>8}", "spans", "two passes s", "walk s", "ratio");
    // (The smoke run: 16 spans only, 256 steps; a debug build takes half a minute for 64.)
    let spans: &[usize] = if full { &[16, 64] } else { &[16] };
    for &n in spans {
        let model = line(n);
        let limit = if full { usize::MAX } else { 256 };
        let mut best = [f64::INFINITY; 2];
        for _ in 0..if full { 3 } else { 1 } {
            for (b, how) in best.iter_mut().zip([WindowSolve::TwoPasses, WindowSolve::Walk]) {
                let t0 = Instant::now();
                let out = run_with_window_solved(&model, false, WindowMode::Auto, how, &mut |s, _| s < limit);
                *b = b.min(t0.elapsed().as_secs_f64());
                assert!(!full || out.is_ok_and(|o| o.window.is_some_and(|w| w.used)), "the window runs the line");
            }
        }
        println!("{:>6} {:>14.3} {:>14.3} {:>7.3}x", n, best[0], best[1], best[1] / best[0]);
    }
}

/// The seed passage at 80 km/h over n × 30 m simply supported spans, smooth, a midspan section
/// per deck, one record every 100 steps (256 spans recorded every step would hold ~20 GB).
fn line(n: usize) -> Model {
    let mut s = load_spec("seed_80");
    s.decks = vec![s.decks[0].clone(); n];
    s.output.sections_m = (0..n).map(|i| 15.0 + 30.0 * i as f64).collect();
    s.irregularity.x_m.clear();
    s.irregularity.r_m.clear();
    s.irregularity.slope.clear();
    s.solver.record_every = 100;
    Model::build(s).unwrap()
}

/// Issue 33's cost per step at 256 spans over that at 4 (target <= 1.5), with the window "auto".
fn window_table(full: bool) {
    let spans: &[usize] = if full { &[4, 16, 64, 256] } else { &[4, 16] };
    println!("\nmoving window (solver.window = \"auto\"), seed train at 80 km/h over n x 30 m, one process:");
    println!(
        "{:>6} {:>8} {:>8} {:>10} {:>11} {:>8} {:>10}",
        "spans", "n_dof", "steps", "ms/step", "passage s", "window", "vs 4 spans"
    );
    let mut first = None;
    for &n in spans {
        let model = line(n);
        let limit = if full { usize::MAX } else { 256 };
        let t0 = Instant::now();
        let out = run_with_window(&model, false, WindowMode::Auto, &mut |s, _| s < limit);
        let dt = t0.elapsed().as_secs_f64();
        let steps = if full { model.n_steps } else { limit.min(model.n_steps) };
        let used = out.as_ref().ok().and_then(|o| o.window.as_ref()).is_some_and(|w| w.used);
        let per = dt / steps as f64;
        let base = *first.get_or_insert(per);
        println!(
            "{:>6} {:>8} {:>8} {:>10.4} {:>11.2} {:>8} {:>9.2}x",
            n,
            model.n_dof(),
            model.n_steps,
            1e3 * per,
            dt,
            if full { used.to_string() } else { "-".into() },
            per / base
        );
    }
    if !full {
        println!("(smoke run, debug build: 256 steps per line; `cargo bench --bench stepper` for the figures)");
    }
}
