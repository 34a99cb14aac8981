//! `cdpr core --rt`: real-time scheduling requests for the loop's thread.
//!
//! [`apply`] asks the kernel, through `libc`, for
//! - `mlockall(MCL_CURRENT | MCL_FUTURE)`: no page faults in the loop (needs
//!   `CAP_IPC_LOCK` or a large enough `RLIMIT_MEMLOCK`);
//! - `SCHED_FIFO` at [`RtRequest::priority`] for the calling thread (needs `CAP_SYS_NICE`
//!   or an `RLIMIT_RTPRIO` at least that high, e.g. `ulimit -r 80`);
//! - the calling thread pinned to CPU [`RtRequest::cpu`] (`sched_setaffinity`), if given.
//!
//! Each request is independent: one refused (no privilege, no such CPU, not Linux) is
//! logged as a `tracing::warn!` naming the request and the OS error, and the loop runs
//! anyway without it. Call it from the loop's own thread, before the loop.

/// What `--rt` asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtRequest {
    /// `SCHED_FIFO` priority (1..=99).
    pub priority: i32,
    /// CPU to pin the loop's thread to.
    pub cpu: Option<usize>,
}

impl Default for RtRequest {
    fn default() -> Self {
        Self {
            priority: 80,
            cpu: None,
        }
    }
}

/// Which requests the kernel granted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RtGranted {
    pub mlockall: bool,
    pub sched_fifo: bool,
    /// True also when no CPU was asked for.
    pub cpu: bool,
}

impl RtGranted {
    /// Everything asked for was granted.
    pub fn all(&self) -> bool {
        self.mlockall && self.sched_fifo && self.cpu
    }
}

/// Applies `req` to the calling thread; warns about each refusal (see the module docs).
#[cfg(target_os = "linux")]
pub fn apply(req: &RtRequest) -> RtGranted {
    use std::io::Error;
    let mut granted = RtGranted::default();

    // SAFETY: plain system calls on the calling process/thread with valid arguments.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        granted.mlockall = true;
    } else {
        tracing::warn!(
            error = %Error::last_os_error(),
            "--rt: mlockall refused; memory stays pageable (needs CAP_IPC_LOCK or a larger RLIMIT_MEMLOCK)"
        );
    }

    let param = libc::sched_param {
        sched_priority: req.priority,
    };
    // SAFETY: `param` is a valid sched_param; pid 0 is the calling thread.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
        granted.sched_fifo = true;
    } else {
        tracing::warn!(
            priority = req.priority,
            error = %Error::last_os_error(),
            "--rt: SCHED_FIFO refused; the loop runs at normal priority (needs CAP_SYS_NICE or RLIMIT_RTPRIO)"
        );
    }

    granted.cpu = match req.cpu {
        None => true,
        Some(cpu) if cpu >= libc::CPU_SETSIZE as usize => {
            tracing::warn!(cpu, "--rt: CPU number out of range; the loop is not pinned");
            false
        }
        Some(cpu) => {
            // SAFETY: a zeroed cpu_set_t is an empty set; `cpu` is below CPU_SETSIZE.
            let ok = unsafe {
                let mut set: libc::cpu_set_t = std::mem::zeroed();
                libc::CPU_SET(cpu, &mut set);
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
            };
            if !ok {
                tracing::warn!(
                    cpu,
                    error = %Error::last_os_error(),
                    "--rt: pinning to the CPU refused; the loop is not pinned"
                );
            }
            ok
        }
    };
    if granted.all() {
        tracing::info!(priority = req.priority, cpu = ?req.cpu, "--rt: SCHED_FIFO, mlockall and CPU granted");
    }
    granted
}

/// Not Linux: nothing is requested; one warning.
#[cfg(not(target_os = "linux"))]
pub fn apply(req: &RtRequest) -> RtGranted {
    tracing::warn!(?req, "--rt: only supported on Linux; the loop runs without it");
    RtGranted {
        cpu: req.cpu.is_none(),
        ..RtGranted::default()
    }
}
