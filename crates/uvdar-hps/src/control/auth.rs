// SPDX-License-Identifier: MIT OR Apache-2.0
//! Who may do what over the control socket, from the peer's `SO_PEERCRED` credentials, and the
//! directories request paths are confined to (`docs/control-protocol.md`, "Authorisation").
//!
//! Reading state (the [`Class::Read`] commands) is for members of the socket's group; changing
//! state (every other command) is for root, the daemon's own user, or members of the configured
//! admin group. Membership counts the peer's primary group and its supplementary groups, read
//! from `/proc/<pid>/status` when it connects.

use std::path::{Component, Path, PathBuf};

use super::protocol::{Class, ControlError, ErrorCode};

/// Credentials of a connected client.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Peer {
    /// Process id (0 when unknown).
    pub pid: i32,
    /// Effective user id.
    pub uid: u32,
    /// Primary group id.
    pub gid: u32,
    /// Supplementary groups.
    pub groups: Vec<u32>,
}

impl Peer {
    /// The credentials of the peer of `stream`; None when the kernel does not tell.
    pub fn of(stream: &impl std::os::fd::AsFd) -> Option<Self> {
        use nix::sys::socket::{getsockopt, sockopt::PeerCredentials};
        let cred = getsockopt(stream, PeerCredentials).ok()?;
        let groups = supplementary_groups(cred.pid()).unwrap_or_default();
        Some(Self {
            pid: cred.pid(),
            uid: cred.uid(),
            gid: cred.gid(),
            groups,
        })
    }

    fn in_group(&self, gid: u32) -> bool {
        self.gid == gid || self.groups.contains(&gid)
    }
}

/// The `Groups:` line of `/proc/<pid>/status`.
fn supplementary_groups(pid: i32) -> Option<Vec<u32>> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = s.lines().find_map(|l| l.strip_prefix("Groups:"))?;
    Some(
        line.split_whitespace()
            .filter_map(|g| g.parse().ok())
            .collect(),
    )
}

/// The authorisation policy of one daemon.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Policy {
    /// The daemon's effective user id.
    pub daemon_uid: u32,
    /// The group owning the socket file: its members may read state.
    pub socket_gid: u32,
    /// Members of this group may change state (`control.admin_group`).
    pub admin_gid: Option<u32>,
}

impl Policy {
    /// Whether `peer` may run a command of `class`.
    pub fn allows(&self, peer: &Peer, class: Class) -> bool {
        let owner = peer.uid == 0 || peer.uid == self.daemon_uid;
        owner
            || match class {
                Class::Read => {
                    peer.in_group(self.socket_gid)
                        || self.admin_gid.is_some_and(|g| peer.in_group(g))
                }
                Class::Change => self.admin_gid.is_some_and(|g| peer.in_group(g)),
            }
    }

    /// The error reply for a refused command.
    pub fn denied(peer: &Peer, cmd: &str) -> ControlError {
        ControlError::new(
            ErrorCode::PermissionDenied,
            format!(
                "{cmd} is not allowed for uid {} (see control.admin_group)",
                peer.uid
            ),
        )
    }
}

/// Resolve `group` (a name or a numeric gid; empty means none) to a gid.
pub fn resolve_group(group: &str) -> Result<Option<u32>, String> {
    if group.is_empty() {
        return Ok(None);
    }
    if let Ok(gid) = group.parse::<u32>() {
        return Ok(Some(gid));
    }
    match nix::unistd::Group::from_name(group) {
        Ok(Some(g)) => Ok(Some(g.gid.as_raw())),
        Ok(None) => Err(format!("no group named {group:?}")),
        Err(e) => Err(format!(
            "cannot look up group {group:?}: {e}",
            e = crate::error::chain(&e)
        )),
    }
}

/// Confine `requested` to `base`: a relative path is taken inside `base`, an absolute one must
/// lie under it; `..` is refused, and no symbolic link below `base` is followed (a link could
/// lead out). Components that do not exist yet are allowed (they will be created inside).
pub fn confine(base: &Path, requested: &Path, what: &str) -> Result<PathBuf, ControlError> {
    let refuse = |why: &str| {
        ControlError::new(
            ErrorCode::PermissionDenied,
            format!("{what} {}: {why}", requested.display()),
        )
    };
    if requested
        .components()
        .any(|c| matches!(c, Component::ParentDir))
    {
        return Err(refuse("'..' is not allowed"));
    }
    let base_abs = std::path::absolute(base).map_err(|_| refuse("bad base directory"))?;
    let base_real = std::fs::canonicalize(&base_abs).unwrap_or_else(|_| base_abs.clone());
    let rel = if requested.is_absolute() {
        requested
            .strip_prefix(&base_abs)
            .or_else(|_| requested.strip_prefix(&base_real))
            .map_err(|_| refuse(&format!("outside {}", base.display())))?
    } else {
        requested
    };
    let mut at = base_real.clone();
    for c in rel.components() {
        match c {
            Component::Normal(n) => at.push(n),
            Component::CurDir => continue,
            _ => return Err(refuse("not a plain path")),
        }
        match std::fs::symlink_metadata(&at) {
            Ok(m) if m.file_type().is_symlink() => {
                return Err(refuse("symbolic links are not followed"))
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    Ok(base_real.join(rel))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn peer(uid: u32, gid: u32, groups: &[u32]) -> Peer {
        Peer {
            pid: 1,
            uid,
            gid,
            groups: groups.to_vec(),
        }
    }

    #[test]
    fn readers_read_admins_change_strangers_nothing() {
        let p = Policy {
            daemon_uid: 900,
            socket_gid: 901,
            admin_gid: Some(902),
        };
        for (who, read, change) in [
            (peer(0, 0, &[]), true, true),
            (peer(900, 5, &[]), true, true),
            (peer(1000, 901, &[]), true, false),
            (peer(1000, 100, &[901]), true, false),
            (peer(1000, 100, &[902]), true, true),
            (peer(1000, 100, &[]), false, false),
        ] {
            assert_eq!(p.allows(&who, Class::Read), read, "{who:?}");
            assert_eq!(p.allows(&who, Class::Change), change, "{who:?}");
        }
        let none = Policy {
            admin_gid: None,
            ..p
        };
        assert!(!none.allows(&peer(1000, 901, &[902]), Class::Change));
    }

    #[test]
    fn paths_stay_inside_their_directory() {
        let d = tempfile::tempdir().unwrap();
        let base = d.path().join("rec");
        std::fs::create_dir(&base).unwrap();
        let real = std::fs::canonicalize(&base).unwrap();
        assert_eq!(
            confine(&base, Path::new("a/b.mcap"), "out").unwrap(),
            real.join("a/b.mcap")
        );
        assert_eq!(
            confine(&base, &base.join("x.mcap"), "out").unwrap(),
            real.join("x.mcap")
        );
        for bad in ["/etc/passwd", "../x", "a/../../x"] {
            let e = confine(&base, Path::new(bad), "out").unwrap_err();
            assert_eq!(e.code, ErrorCode::PermissionDenied, "{bad}");
        }
        std::os::unix::fs::symlink("/etc", base.join("etc")).unwrap();
        let e = confine(&base, Path::new("etc/passwd"), "play").unwrap_err();
        assert!(
            e.message.contains("symbolic"),
            "{e}",
            e = crate::error::chain(&e)
        );
    }
}
