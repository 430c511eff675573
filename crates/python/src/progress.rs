//! The `progress` argument of `ftw.evaluate` and `ftw.design`: a callable
//! that receives each event (a dict with `phase` and `elapsed`), or `True`
//! for the package's display (`ftw/_progress.py`: a tqdm bar when tqdm is
//! installed, a notebook widget under Jupyter, else one line on stderr).

use pyo3::prelude::*;
use pyo3::types::PyBool;

/// The callback for `progress`: `None` and `False` are none, `True` is a
/// new `ftw._progress.Display(what)`, a callable is itself.
pub fn callback<'py>(
    py: Python<'py>,
    progress: Option<Bound<'py, PyAny>>,
    what: &str,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    match progress {
        None => Ok(None),
        Some(p) if p.is_instance_of::<PyBool>() => {
            if p.is_truthy()? {
                let display = py.import("ftw._progress")?.getattr("Display")?;
                Ok(Some(display.call1((what,))?))
            } else {
                Ok(None)
            }
        }
        Some(p) if p.is_callable() => Ok(Some(p)),
        Some(p) => Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "progress: expected True, False, None or a callable taking an event dict, got {}",
            p.get_type().name()?
        ))),
    }
}

/// Ends a display (its `close()`, when it has one) after the run, also
/// when the run failed.
pub fn close(callback: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
    match callback {
        Some(c) if c.hasattr("close")? => c.call_method0("close").map(|_| ()),
        _ => Ok(()),
    }
}
