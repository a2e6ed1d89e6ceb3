//! The machine's processes from /proc, for tests that check nothing is
//! left running (Linux only).

/// A live process: pid, parent pid, session id.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Process {
    pub pid: u32,
    pub parent: u32,
    pub session: u32,
}

/// Every live process (a zombie has ended; reaping it is its parent's
/// business, and in a container pid 1 may never do it).
pub fn all() -> Vec<Process> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else { return out };
    for entry in entries.flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else { continue };
        // `pid (comm) state ppid pgrp session ...`; comm may hold spaces.
        let Some((_, rest)) = stat.rsplit_once(')') else { continue };
        let f: Vec<&str> = rest.split_whitespace().collect();
        if f.first() == Some(&"Z") {
            continue;
        }
        if let (Some(parent), Some(session)) = (f.get(1).and_then(|v| v.parse().ok()), f.get(3).and_then(|v| v.parse().ok())) {
            out.push(Process { pid, parent, session });
        }
    }
    out
}

/// The live children of `pid`.
pub fn children(pid: u32) -> Vec<u32> {
    all().into_iter().filter(|p| p.parent == pid).map(|p| p.pid).collect()
}

/// Whether `pid` is alive.
pub fn alive(pid: u32) -> bool {
    all().iter().any(|p| p.pid == pid)
}
