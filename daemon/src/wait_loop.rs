//! The wake-up loop of the daemon's processes: a WaitSet's events handed to one handler
//! until it asks to stop, fails, or SIGINT/SIGTERM ends the wait.

use crate::ipc::Ipc;
use anyhow::{anyhow, Result};
use iceoryx2::prelude::*;

/// Calls `handle` for every event of `waitset` until it returns `Ok(true)` (done) or an
/// error, which is returned; a termination request ends the loop with `Ok`.
pub(crate) fn serve_events(
    waitset: &WaitSet<Ipc>,
    mut handle: impl FnMut(WaitSetAttachmentId<Ipc>) -> Result<bool>,
) -> Result<()> {
    let mut failure = None;
    let result = waitset.wait_and_process(|id| match handle(id) {
        Ok(false) => CallbackProgression::Continue,
        Ok(true) => CallbackProgression::Stop,
        Err(e) => {
            failure = Some(e);
            CallbackProgression::Stop
        }
    });
    if let Some(e) = failure {
        return Err(e);
    }
    result.map_err(|e| anyhow!("waitset: {e:?}"))?;
    Ok(())
}
