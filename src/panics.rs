//! Panics reported as one line. The library returns errors rather than
//! panicking; should a defect panic anyway, [`caught`] turns it into an
//! error for the one item it hit (a frame), and the hook [`report`] keeps
//! its text and backtrace off the terminal: a caught panic's message and
//! place are handed to [`caught`], an uncaught one is printed as one line.

use std::cell::{Cell, RefCell};
use std::panic::{AssertUnwindSafe, PanicHookInfo};

thread_local! {
    /// Whether this thread is inside [`caught`].
    static CATCHING: Cell<bool> = const { Cell::new(false) };
    /// The message and place of the panic [`caught`] is about to see.
    static LAST: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// The panic hook to install (`std::panic::set_hook`) in a program:
/// silent for a panic that [`caught`] will report, one line on stderr for
/// any other (no backtrace, whatever `RUST_BACKTRACE` says).
pub fn report(info: &PanicHookInfo<'_>) {
    let text = describe(info);
    if CATCHING.with(Cell::get) {
        LAST.with(|l| *l.borrow_mut() = Some(text));
    } else {
        eprintln!("error: internal error: {text}");
    }
}

/// A panic's message and place, in one line.
fn describe(info: &PanicHookInfo<'_>) -> String {
    let msg = payload_text(info.payload()).replace('\n', " ");
    match info.location() {
        Some(l) => format!("{msg} (at {}:{})", l.file(), l.line()),
        None => msg,
    }
}

/// Runs `f`; a panic in it becomes `Err` with its message (and, with
/// [`report`] installed, its place) instead of unwinding further.
pub fn caught<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    let was = CATCHING.with(|c| c.replace(true));
    let r = std::panic::catch_unwind(AssertUnwindSafe(f));
    CATCHING.with(|c| c.set(was));
    r.map_err(|p| {
        LAST.with(|l| l.borrow_mut().take())
            .unwrap_or_else(|| payload_text(&*p))
    })
}

/// A panic payload's message (`panic!` gives a `&str` or a `String`).
fn payload_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_caught_panic_is_an_error_with_its_message_and_place() {
        std::panic::set_hook(Box::new(report));
        let r: Result<(), String> = caught(|| panic!("boom {}", 7));
        let _ = std::panic::take_hook();
        let msg = r.unwrap_err();
        assert!(msg.starts_with("boom 7 (at "), "{msg}");
        assert!(msg.contains("panics.rs"), "{msg}");
        // Nothing is left for the next panic, and values pass through.
        assert_eq!(caught(|| 3), Ok(3));
        assert!(LAST.with(|l| l.borrow().is_none()));
        assert!(!CATCHING.with(Cell::get));
    }
}
