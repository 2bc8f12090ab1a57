//! Progress bars: the quantity in its unit, the elapsed time and the time
//! left (ETA); hidden with `--quiet`, or when standard error is not a
//! terminal.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `len` units called `unit` (e.g. `robot s`, `seeds`).
pub(crate) fn bar(show: bool, len: u64, unit: &str, message: &str) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(len);
    let template = format!(
        "{{msg}} [{{bar:30}}] {{human_pos}}/{{human_len}} {unit}, {{elapsed}} elapsed, ETA {{eta}}"
    );
    if let Ok(style) = ProgressStyle::with_template(&template) {
        b.set_style(style.progress_chars("=> "));
    }
    b.set_message(message.to_string());
    b
}
