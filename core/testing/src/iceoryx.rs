//! Isolated iceoryx2 configs, so that tests (and benchmarks) run in parallel on one host.

use std::sync::atomic::{AtomicU32, Ordering};

use cdpr_msgs::{check_id, NameError};
use iceoryx2::config::Config;
use iceoryx2::prelude::{ipc, FileName, SemanticString};

/// Longest accepted [`isolated_config`] tag: the prefix becomes part of every shared-memory
/// file name, whose length the OS bounds.
const MAX_TAG_LEN: usize = 24;

/// An iceoryx2 config whose resources cannot collide with any other process's or test's.
///
/// iceoryx2 services are global to the host: two tests that open `cdpr/sim/telemetry` at
/// once would talk to each other, and a test whose payload differs from a stale service's
/// gets `IncompatibleTypes`. Every file and shared-memory segment iceoryx2 creates is named
/// with `config.global.prefix`, so a unique prefix is a private namespace. The prefix is
/// `cdpr_<tag>_<pid>_<n>_`, with `n` counting calls in this process: parallel test
/// binaries differ by pid, parallel tests in one binary by `n`. Pass the same config to
/// every node that must talk to each other: `NodeBuilder::new().config(&config)` (the
/// returned guard derefs to [`Config`]).
///
/// Starting from `Config::default()` rather than the global config also means no config
/// file is looked up, so the "no config file" warning is not printed.
///
/// `tag` (1 to 24 bytes of `[A-Za-z0-9_-]`) only makes leftovers recognisable, e.g. after a
/// crashed test: `ls /dev/shm | grep cdpr_<tag>`.
pub fn isolated_config(tag: &str) -> Result<IsolatedConfig, NameError> {
    static CALLS: AtomicU32 = AtomicU32::new(0);
    check_id("isolation tag", tag, MAX_TAG_LEN)?;
    let n = CALLS.fetch_add(1, Ordering::Relaxed);
    let prefix = format!("cdpr_{tag}_{}_{n}_", std::process::id());
    let mut config = Config::default();
    config.global.prefix =
        FileName::new(prefix.as_bytes()).expect("a checked tag always makes a valid file name");
    Ok(IsolatedConfig { config })
}

/// The config made by [`isolated_config`]; derefs to [`Config`].
///
/// Why a guard and not a bare `Config`: iceoryx2 keeps one 16-byte "global management"
/// shared-memory segment per prefix (`/dev/shm/<prefix>..._node.<version>.global_mgmt`) and
/// never removes it, since other processes of the same prefix may still use it. With a
/// fresh prefix per test that would leave a file behind on every test run, so the guard
/// removes it on drop. That is sound because nothing else can use this prefix: it contains
/// this process's id and a per-process counter. Nodes still alive at that point keep
/// working (the segment is only read while a node is being created); a node created from a
/// clone of the config after the drop re-creates the segment and merely leaks it again.
#[derive(Debug)]
pub struct IsolatedConfig {
    config: Config,
}

impl IsolatedConfig {
    /// The underlying config.
    pub fn config(&self) -> &Config {
        &self.config
    }
}

impl core::ops::Deref for IsolatedConfig {
    type Target = Config;
    fn deref(&self) -> &Config {
        &self.config
    }
}

impl Drop for IsolatedConfig {
    fn drop(&mut self) {
        // SAFETY: the prefix is unique to this guard (pid + counter), so no other process
        // uses this iceoryx2 domain; see the type's docs for nodes of this process.
        // `testing::remove_global_mgmt_segment` is iceoryx2's own (doc-hidden) test cleanup;
        // `tests/ipc.rs` checks that it still removes the segment.
        let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&self.config) };
    }
}
