//! `peg ctl`: the control socket of a running game, and the requests it
//! queues, done by the host at the next tick boundary.

use super::*;

impl<L: Link> MultiProcess<L> {
    /// At a tick boundary: restarts a dead world, then does the `peg ctl`
    /// requests that came since the last tick.
    pub(super) fn serve_requests(&mut self) -> Result<(), String> {
        if self.world.is_some()
            && let Some(st) = self.procs[0].poll()
        {
            self.restart_world(&format!("exited ({st})"))?;
        }
        let reqs: Vec<String> = std::mem::take(&mut *self.requests.lock().expect("requests"));
        for r in reqs {
            let (verb, rest) = r.split_once(' ').unwrap_or((&r, ""));
            let (role, cmd) = rest.split_once('\t').unwrap_or((rest, ""));
            let Some(i) = self.seats.iter().position(|s| s.role.name() == role) else {
                continue;
            };
            match verb {
                "restart" => {
                    self.restart(
                        i,
                        "restart requested by peg ctl",
                        EventKind::CtlRestart,
                        None,
                    )?;
                }
                "replace" => {
                    let argv = Commands::split_beside_peg(cmd);
                    let previous = self.seats[i].argv.clone();
                    if let Err(e) = self.restart(
                        i,
                        "replacement requested by peg ctl",
                        EventKind::Replace,
                        Some(argv),
                    ) {
                        // A replacement that cannot start or attach must not
                        // end the game: the previous program takes the seat
                        // again, from the same state.
                        tracing::warn!(role, error = %e, "replacement failed: the previous program goes on");
                        self.restart(
                            i,
                            &format!(
                                "replacement `{cmd}` failed ({e}); the previous program goes on"
                            ),
                            EventKind::CtlRestart,
                            Some(previous),
                        )?;
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// The processes and their states (what `peg ctl status` shows).
    pub fn status(&self) -> Status {
        self.status.lock().expect("status lock").clone()
    }
}

/// The control channel of a running game: a Unix socket in the game's
/// domain folder answering one-line requests (`status`) with one JSON line.
pub(super) struct CtlServer {
    path: PathBuf,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl CtlServer {
    pub(super) fn start(
        path: &Path,
        status: Arc<Mutex<Status>>,
        requests: Arc<Mutex<Vec<String>>>,
    ) -> Result<CtlServer, ProcessError> {
        let _ = std::fs::remove_file(path);
        let listener = UnixListener::bind(path).map_err(|source| ProcessError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("peg-ctl".into())
            .spawn(move || {
                for conn in listener.incoming() {
                    if flag.load(Ordering::SeqCst) {
                        break;
                    }
                    if let Ok(c) = conn {
                        let _ = serve(c, &status, &requests);
                    }
                }
            })
            .map_err(|source| ProcessError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(CtlServer {
            path: path.to_path_buf(),
            stop,
            thread: Some(thread),
        })
    }

    pub(super) fn stop(mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wake the accept.
        let _ = UnixStream::connect(&self.path);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

pub(super) fn serve(
    c: UnixStream,
    status: &Mutex<Status>,
    requests: &Mutex<Vec<String>>,
) -> std::io::Result<()> {
    c.set_read_timeout(Some(Duration::from_secs(2)))?;
    c.set_write_timeout(Some(Duration::from_secs(2)))?;
    let mut line = String::new();
    BufReader::new(&c).read_line(&mut line)?;
    let reply = match line.trim() {
        "status" => serde_json::to_string(&*status.lock().expect("status lock"))
            .unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}")),
        r if r.starts_with("restart ") || r.starts_with("replace ") => {
            let (verb, rest) = r.split_once(' ').unwrap_or((r, ""));
            let (role, cmd) = rest.split_once('\t').unwrap_or((rest, ""));
            let (role, cmd) = (role.trim(), cmd.trim());
            let seat = status
                .lock()
                .expect("status lock")
                .processes
                .iter()
                .find(|p| p.role == role && p.role != "world" && p.role != "supervisor")
                .map(|p| p.remote);
            if seat.is_none() {
                serde_json::json!({"error": format!("no agent `{role}` in this game")}).to_string()
            } else if verb == "replace" && seat == Some(true) {
                serde_json::json!({"error": format!(
                    "the {role}'s seat is remote: the supervisor starts no process for it. Start the \
                     replacement on its host (peg-agent ... --keep-seat) after stopping the process there; \
                     it takes the seat with the game's state. `peg ctl restart {role}` lets the \
                     holder go and waits for the next process to join"
                )})
                .to_string()
            } else if verb == "replace" && cmd.is_empty() {
                serde_json::json!({"error": "replace needs a command line (--cmd)"}).to_string()
            } else {
                requests
                    .lock()
                    .expect("requests")
                    .push(format!("{verb} {role}\t{cmd}"));
                serde_json::json!({"ok": true, verb: role, "cmd": cmd, "at": "next tick"})
                    .to_string()
            }
        }
        other => serde_json::json!({
            "error": format!("`{other}`: expected `status`, `restart ROLE` or `replace ROLE\tCMD`")
        })
        .to_string(),
    };
    let mut w = &c;
    w.write_all(reply.as_bytes())?;
    w.write_all(b"\n")
}

/// The control socket of the running game `game`: in its iceoryx2 domain
/// (under `base`), or in its socket folder (`--transport uds`).
fn ctl_socket(game: &str, base: &Path) -> Result<PathBuf, ProcessError> {
    let path = Domain::under(game, base)?.ctl_socket();
    if path.exists() {
        return Ok(path);
    }
    let dirs = peg_ipc::uds::socket_dirs(game, Path::new(peg_ipc::uds::SOCKET_BASE));
    Ok(dirs
        .into_iter()
        .map(|d| d.join("ctl.sock"))
        .find(|p| p.exists())
        .unwrap_or(path))
}

/// Asks the running game `game` (domains under `base`) one control request.
pub fn ctl_request(game: &str, base: &Path, request: &str) -> Result<String, ProcessError> {
    let path = ctl_socket(game, base)?;
    let io = |source| ProcessError::Io {
        path: path.clone(),
        source,
    };
    let c = UnixStream::connect(&path).map_err(io)?;
    c.set_read_timeout(Some(Duration::from_secs(5)))
        .map_err(io)?;
    let mut w = &c;
    w.write_all(request.as_bytes()).map_err(io)?;
    w.write_all(b"\n").map_err(io)?;
    let mut line = String::new();
    BufReader::new(&c).read_line(&mut line).map_err(io)?;
    Ok(line)
}
