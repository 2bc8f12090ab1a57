//! `crosstrack emulate SCENARIO.toml --link PATH`: the emulated robot — the
//! bridge, the DG96 model, two HCTL-1100 emulators, and the plant and sonars
//! of the scenario's `[plant]` and `[sonar]` — served on a pseudo-terminal,
//! with PATH a symlink to it.
//!
//! The emulator keeps its own handle on the pty's slave side open, so a
//! controller may connect, disconnect and connect again; each scored run
//! starts with `Reset`. It serves until it is interrupted (Ctrl-C or
//! SIGTERM), and then removes its link.
//!
//! The link is never put over something else: an existing path is refused
//! — a file, a directory, a symlink to anything but a pseudo-terminal, and
//! a live link (its pseudo-terminal exists: another emulator serves it) —
//! except the dangling link of an emulator that was killed (SIGKILL), which
//! is replaced. `[faults]` must be empty: the emulator injects nothing
//! (faults are injected on the controller's side, `crosstrack run --port`).

use std::cell::RefCell;
use std::io::{ErrorKind, Read, Write};
use std::path::Path;
use std::time::Duration;

use serialport::{SerialPort, TTYPort};

use crosstrack_sim::emulation;
use crosstrack_sim::register::{self, HctlLoop};
use crosstrack_sim::scenario::Scenario;

use crate::exit::Error;
use crate::interrupt::{self, Partial};

/// How long one read of the pty waits for bytes; bounds nothing but the
/// idle loop's wake-ups.
const READ_TIMEOUT: Duration = Duration::from_millis(50);

/// Serves the emulated robot of `scenario` on a new pty linked at `link`.
///
/// # Errors
/// Status 2 when the link cannot be made (see the module docs) or the
/// scenario cannot be emulated; status 1 when the pty fails while serving.
pub(crate) fn serve(scenario: &Scenario, link: &Path, verbose: bool) -> Result<(), Error> {
    let config = scenario.plant_config().map_err(Error::input)?;
    if !scenario.faults_config().map_err(Error::input)?.none() {
        return Err(Error::input(
            "[faults]: the emulator injects no faults; put them in the scenario of `crosstrack run --port` \
             (the controller's side), and leave [faults] empty here",
        ));
    }
    let hctl = HctlLoop::default();
    let pty = |e: serialport::Error| Error::failed(format!("pseudo-terminal: {e}"));
    let (mut master, slave) = TTYPort::pair().map_err(pty)?;
    master.set_timeout(READ_TIMEOUT).map_err(pty)?;
    let device = slave
        .name()
        .ok_or_else(|| Error::failed("pseudo-terminal: the slave side has no name"))?;
    let _link = Link::make(link, &device)?;

    let board = RefCell::new(register::board(&hctl));
    let identity = emulation::plant_identity(scenario).map_err(Error::input)?;
    let mut server = emulation::server(&config, &hctl, scenario.seed, &board, Some(identity))
        .map_err(|e| Error::input(format!("emulator: {e}")))?;
    if verbose {
        eprintln!(
            "serving the emulated robot on {} -> {device} (c_r_true {:.5}); Ctrl-C stops",
            link.display(),
            config.c_r_true()
        );
    }
    let mut idle = true;
    let mut buf = [0_u8; 1024];
    let mut out = Vec::with_capacity(1024);
    loop {
        let n = match master.read(&mut buf) {
            Ok(n) => n,
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::Interrupted) => 0,
            Err(e) => return Err(Error::failed(format!("{device}: {e}"))),
        };
        if idle != (n == 0) {
            idle = n == 0;
            if !idle {
                log::info!("a controller is talking on {device}");
            }
        }
        out.clear();
        server.feed(buf.get(..n).unwrap_or(&[]), |bytes| {
            out.extend_from_slice(bytes);
        });
        if !out.is_empty() {
            match master.write_all(&out) {
                // Nobody reading (a controller that went away with a full
                // buffer): the answers are lost, as on a real line.
                Err(e) if e.kind() == ErrorKind::TimedOut => {}
                Err(e) => return Err(Error::failed(format!("{device}: {e}"))),
                Ok(()) => {}
            }
        }
    }
}

/// The emulator's link: made only where nothing of anyone else's is, and
/// removed when the emulator ends (by an error, or an interrupt through
/// [`interrupt`]).
struct Link {
    path: std::path::PathBuf,
    _partial: Partial,
}

impl Link {
    /// Makes `link` a symlink to `device` (see the module docs for what is
    /// refused).
    fn make(link: &Path, device: &str) -> Result<Self, Error> {
        let shown = link.display();
        match std::fs::symlink_metadata(link) {
            Ok(m) if m.file_type().is_symlink() => {
                let target =
                    std::fs::read_link(link).map_err(|e| Error::input(format!("{shown}: {e}")))?;
                if !target.starts_with("/dev/pts") {
                    return Err(Error::input(format!(
                        "--link {shown}: exists (a symlink to {}), and no emulator made it; not replacing it",
                        target.display()
                    )));
                }
                if target.exists() {
                    return Err(Error::input(format!(
                        "--link {shown}: a live link to {} (another emulator is serving it); \
                         stop that one or choose another --link",
                        target.display()
                    )));
                }
                log::warn!(
                    "replacing {shown} -> {}, the stale link of a killed emulator",
                    target.display()
                );
                std::fs::remove_file(link).map_err(|e| Error::input(format!("{shown}: {e}")))?;
            }
            Ok(_) => {
                return Err(Error::input(format!(
                    "--link {shown}: exists and is not a symlink; not replacing it"
                )));
            }
            Err(e) if e.kind() == ErrorKind::NotFound => {}
            Err(e) => return Err(Error::input(format!("{shown}: {e}"))),
        }
        std::os::unix::fs::symlink(device, link)
            .map_err(|e| Error::input(format!("--link {shown}: {e}")))?;
        Ok(Self {
            path: link.to_path_buf(),
            _partial: Partial::new(link),
        })
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        interrupt::remove(&self.path);
    }
}
