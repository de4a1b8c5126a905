//! Running: one spec (`simulate`), many specs (`simulate_many`) and prepared models (`run`),
//! each returning the run's records as a dict of arrays (`output_dict`).
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::errors::{to_py_err, to_py_err_in};
use super::harness::guarded;
use super::model::{irregularity, Profile, PyModel};
use crate::error::TtbiError;
use crate::fe::recorder::Records;
use crate::fe::stepper::{RunOutput, WindowMode};

fn mat<'py>(py: Python<'py>, v: Vec<f64>, rows: usize, cols: usize) -> PyResult<Bound<'py, PyAny>> {
    let a = Array2::from_shape_vec((rows, cols), v)
        .map_err(|e| PyRuntimeError::new_err(format!("internal shape error: {e}")))?;
    Ok(a.into_pyarray(py).into_any())
}

/// Run a simulation. `spec_json`: the resolved model (see rust/spec/). `progress`: optional
/// callable(step, total) called about every 256 steps from the stepping thread.
#[pyfunction]
#[pyo3(signature = (spec_json, full_field=false, progress=None, profile=None))]
pub(super) fn simulate<'py>(
    py: Python<'py>,
    spec_json: String,
    full_field: bool,
    progress: Option<Py<PyAny>>,
    profile: Option<Profile<'py>>,
) -> PyResult<Bound<'py, PyDict>> {
    let profile = profile.map(irregularity);
    let out = guarded(py, progress, move |cb| {
        crate::spec_from(&spec_json, profile).and_then(|spec| crate::simulate_spec(spec, full_field, cb))
    })?
    .map_err(to_py_err)?;
    output_dict(py, out)
}

/// Run many simulations, in lockstep ensembles where their effective infrastructure matrices
/// are identical (rust/fe/stepper/groups.rs); returns one dict per spec, in order, each as `simulate`'s.
/// `progress(steps done, total)` counts the steps of all runs. An error names the spec index
/// ("case i: ...").
#[pyfunction]
#[pyo3(signature = (spec_jsons, full_field=false, progress=None, profiles=None))]
pub(super) fn simulate_many<'py>(
    py: Python<'py>,
    spec_jsons: Vec<String>,
    full_field: bool,
    progress: Option<Py<PyAny>>,
    profiles: Option<Vec<Profile<'py>>>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let profiles: Vec<Option<crate::spec::IrregularitySpec>> = match profiles {
        Some(p) if p.len() == spec_jsons.len() => p.into_iter().map(|p| Some(irregularity(p))).collect(),
        Some(p) => {
            return Err(PyValueError::new_err(format!("profiles: {} given for {} specs", p.len(), spec_jsons.len())))
        }
        None => (0..spec_jsons.len()).map(|_| None).collect(),
    };
    let outs =
        guarded(py, progress, move |cb| crate::simulate_many_with_profiles(&spec_jsons, profiles, full_field, cb))?;
    let outs = outs.map_err(|(i, e)| to_py_err_in(e, &format!("case {i}: ")))?;
    outs.into_iter().map(|o| output_dict(py, o)).collect()
}

/// The extremes of every step's motion (stepper/peaks.rs) as (n, 2) arrays [min, max], keys
/// "peak_<quantity>"; the on-deck contact extremes also with their time (s) and x (m), NaN for a
/// wheel never on a deck.
fn peaks_into(py: Python<'_>, d: &Bound<'_, PyDict>, p: &crate::fe::stepper::Peaks) -> PyResult<()> {
    use crate::fe::stepper::{Motion, Range, Sampled};
    let pairs = |rs: Vec<Option<Range>>, f: fn(&Range) -> [f64; 2]| -> Vec<f64> {
        rs.iter().flat_map(|r| r.as_ref().map_or([f64::NAN; 2], f)).collect()
    };
    let put = |name: &str, rs: Vec<Option<Range>>, f: fn(&Range) -> [f64; 2]| -> PyResult<()> {
        let n = rs.len();
        d.set_item(name, mat(py, pairs(rs, f), n, 2)?)
    };
    let val: fn(&Range) -> [f64; 2] = |r| [r.min, r.max];
    let motion = |v: &mut dyn Iterator<Item = &Motion>| v.map(|m| Some(m.range)).collect::<Vec<_>>();
    let sampled = |v: &mut dyn Iterator<Item = &Sampled>| v.map(|m| m.range).collect::<Vec<_>>();
    put("peak_section_displacement", motion(&mut p.sections.iter().map(|s| &s.disp)), val)?;
    put("peak_section_rotation", motion(&mut p.sections.iter().map(|s| &s.rotation)), val)?;
    put("peak_section_moment", motion(&mut p.sections.iter().map(|s| &s.moment)), val)?;
    put("peak_section_acceleration", sampled(&mut p.sections.iter().map(|s| &s.acc)), val)?;
    put("peak_deck_end_displacement", motion(&mut p.end_disp.iter()), val)?;
    put("peak_deck_end_rotation", motion(&mut p.end_rotation.iter()), val)?;
    put("peak_contact_force", sampled(&mut p.contact.iter()), val)?;
    put("peak_contact_force_on_deck", sampled(&mut p.contact_on_deck.iter()), val)?;
    put("peak_contact_force_on_deck_t", sampled(&mut p.contact_on_deck.iter()), |r| [r.t_min, r.t_max])?;
    put("peak_vehicle_acceleration", sampled(&mut p.vehicle_acc.iter()), val)?;
    let x: Vec<f64> = p.contact_on_deck_x.iter().flatten().copied().collect();
    d.set_item("peak_contact_force_on_deck_x", mat(py, x, p.contact_on_deck_x.len(), 2)?)?;
    Ok(())
}

/// The histories a recorder holds (`Records::take_histories`), moved into `d` as arrays:
/// "t" (n,), every other (n, values per record), also when a record has none of them (n, 0).
fn histories_into(py: Python<'_>, d: &Bound<'_, PyDict>, r: &mut Records) -> PyResult<()> {
    let (n, histories) = r.take_histories();
    for (name, width, v) in histories {
        match width {
            None => d.set_item(name, PyArray1::from_vec(py, v))?,
            Some(w) => d.set_item(name, mat(py, v, n, w)?)?,
        }
    }
    Ok(())
}

fn output_dict<'py>(py: Python<'py>, mut out: RunOutput) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    histories_into(py, &d, &mut out.records)?;
    d.set_item("section_x", PyArray1::from_vec(py, out.section_x))?;
    d.set_item("deck_end_x", PyArray1::from_vec(py, out.end_x))?;
    d.set_item("vehicle_dof_names", out.dof_names)?;
    d.set_item("body_dofs", out.body_dofs)?;
    d.set_item("wheel_offsets", PyArray1::from_vec(py, out.wheel_offsets))?;
    d.set_item("static_contact_force", PyArray1::from_vec(py, out.static_contact_force))?;
    d.set_item(
        "loss_of_contact_steps",
        PyArray1::from_vec(py, out.loss_of_contact_steps.into_iter().map(|x| x as i64).collect::<Vec<i64>>()),
    )?;
    d.set_item("loss_of_contact_time_s", out.loss_of_contact_time_s)?;
    peaks_into(py, &d, &out.peaks)?;
    if let Some(w) = &out.window {
        let wd = PyDict::new(py);
        wd.set_item("used", w.used)?;
        wd.set_item("ahead_m", w.ahead_m)?;
        wd.set_item("behind_m", w.behind_m)?;
        wd.set_item("note", &w.note)?;
        wd.set_item("estimated_error", w.estimated_error)?;
        wd.set_item("ahead_static_ratio", w.ahead_static_ratio)?;
        wd.set_item("rear_cut_force_ratio", w.rear_cut_force_ratio)?;
        wd.set_item("tail_projection_error", w.tail_projection_error)?;
        for (k, v) in [
            ("jumps", w.jumps),
            ("factors_built", w.factors_built),
            ("factors_reused", w.factors_reused),
            ("mode_sets_built", w.mode_sets_built),
            ("mode_sets_reused", w.mode_sets_reused),
            ("decks_continued", w.decks_continued),
            ("decks_settled", w.decks_settled),
            ("max_continued", w.max_continued),
            ("max_window_dofs", w.max_window_dofs),
            ("max_modes_kept", w.max_modes_kept),
            ("max_tail_coords", w.max_tail_coords),
            ("modes_pruned", w.modes_pruned),
            ("columns_kept_at_jumps", w.columns_kept_at_jumps),
        ] {
            wd.set_item(k, v)?;
        }
        d.set_item("window", wd)?;
    }
    let info = PyDict::new(py);
    let i = &out.info;
    info.set_item("n_dof", i.n_dof)?;
    info.set_item("n_steps", i.n_steps)?;
    info.set_item("factor_nnz", i.factor_nnz)?;
    info.set_item("columns_computed", i.columns_computed)?;
    info.set_item("columns_max_live", i.columns_max_live)?;
    info.set_item("newton_iterations_total", i.newton_iterations_total)?;
    info.set_item("newton_iterations_max", i.newton_iterations_max)?;
    info.set_item("setup_s", i.setup_s)?;
    info.set_item("stepping_s", i.stepping_s)?;
    info.set_item("ensemble_size", i.ensemble_size)?;
    d.set_item("info", info)?;
    Ok(d)
}

/// The window mode `window` ("off" or "auto") and `window_margins` ((ahead_m, behind_m), not
/// with "off") ask for; None for neither.
fn window_mode(window: Option<&str>, margins: Option<(f64, f64)>) -> PyResult<Option<WindowMode>> {
    Ok(match (window, margins) {
        (Some("off"), Some(_)) => {
            return Err(PyValueError::new_err(
                "window_margins given with window = 'off' (the full model has no margins): give window = 'auto' or leave window_margins out",
            ))
        }
        (_, Some((ahead_m, behind_m))) => Some(WindowMode::Margins { ahead_m, behind_m }),
        (Some("auto"), None) => Some(WindowMode::Auto),
        (Some("off"), None) => Some(WindowMode::Off),
        (None, None) => None,
        (Some(other), None) => {
            return Err(PyValueError::new_err(format!("solver.window = {other:?}: expected 'auto' or 'off'")))
        }
    })
}

/// Run prepared models, in lockstep ensembles where their effective infrastructure matrices
/// are identical (rust/fe/stepper/groups.rs); one dict per model, in order, as `simulate`'s.
/// `progress(steps done, total)` counts the steps of all runs. With several models an error
/// names the model's index ("case i: ...").
///
/// `window` ("off" or "auto") or `window_margins` ((ahead_m, behind_m), not with "off") asks
/// for the moving window (rust/fe/stepper/window); every dict then has "window" (what was
/// run). Of several models, each one whose own run would step the window steps it alone; the
/// others run the full model in lockstep (`run_many_with_window`). Without either: lockstep,
/// no "window" entry.
#[pyfunction]
#[pyo3(signature = (models, full_field=false, progress=None, window=None, window_margins=None))]
pub(super) fn run<'py>(
    py: Python<'py>,
    models: Vec<PyRef<'py, PyModel>>,
    full_field: bool,
    progress: Option<Py<PyAny>>,
    window: Option<String>,
    window_margins: Option<(f64, f64)>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let refs: Vec<&crate::Model> = models.iter().map(|m| &m.model).collect();
    let several = refs.len() > 1;
    let mode = window_mode(window.as_deref(), window_margins)?;
    let outs = guarded(py, progress, move |cb| match (mode, refs.as_slice()) {
        (Some(m), [one]) => {
            crate::fe::stepper::run_with_window(one, full_field, m, cb).map(|o| vec![o]).map_err(|e| (0, e))
        }
        (Some(m), _) => crate::fe::stepper::run_many_with_window(&refs, full_field, m, cb),
        (None, _) => crate::fe::stepper::run_many(&refs, full_field, cb),
    })?;
    let outs = outs.map_err(|(i, e)| if several { to_py_err_in(e, &format!("case {i}: ")) } else { to_py_err(e) })?;
    outs.into_iter().map(|o| output_dict(py, o)).collect()
}

/// Run a prepared model with its records streamed: every chunk of records (a few MB,
/// `fe::recorder::STREAM_CHUNK_BYTES`) is handed to `sink(chunk)` as a dict of the histories
/// (the keys and shapes of `run`'s, rows of that chunk), the GIL taken only for that call; the
/// dict returned is `run`'s with the histories of the records after the last chunk. An
/// exception raised by `sink` stops the run at once and is raised as itself. `window` and
/// `window_margins` as `run`'s (the same plan: the moving window where it runs held, and the
/// dict's "window" says what ran); without either, the full model and no "window" entry.
#[pyfunction]
#[pyo3(signature = (model, sink, full_field=false, progress=None, window=None, window_margins=None))]
pub(super) fn run_streamed<'py>(
    py: Python<'py>,
    model: PyRef<'py, PyModel>,
    sink: Py<PyAny>,
    full_field: bool,
    progress: Option<Py<PyAny>>,
    window: Option<String>,
    window_margins: Option<(f64, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    let model = &model.model;
    let mode = window_mode(window.as_deref(), window_margins)?;
    let mut sink_err: Option<PyErr> = None;
    let slot = &mut sink_err;
    let out = guarded(py, progress, move |cb| {
        let hand_over = move |r: &mut Records| {
            Python::attach(|py| {
                let d = PyDict::new(py);
                match histories_into(py, &d, r).and_then(|_| sink.call1(py, (d,))) {
                    Ok(_) => Ok(()),
                    Err(e) => {
                        *slot = Some(e);
                        Err(TtbiError::Interrupted("stopped: the record sink raised an exception".into()))
                    }
                }
            })
        };
        match mode {
            Some(m) => crate::fe::stepper::run_with_window_streamed(model, full_field, m, Box::new(hand_over), cb),
            None => crate::fe::stepper::run_streamed(model, full_field, Box::new(hand_over), cb),
        }
    })?;
    if let Some(e) = sink_err {
        return Err(e);
    }
    output_dict(py, out.map_err(to_py_err)?)
}
