//! `peg run --watch`: a live terminal view of an in-process game (ratatui
//! over crossterm). The map shows the area around the agents (terrain
//! classes, obstacles, destinations, the paths so far, the agents), the
//! panel the tick, each agent's cell, moves, violations, last step kind
//! and decision latency. `peg ctl watch` draws a running multi-process
//! game the same way from its committed states (cells only: the panel
//! then leaves out what the state does not carry).
//!
//! The terminal is restored when the game ends, on an error, on a panic
//! (hook) and when the user stops the game (`q`, `Esc`, Ctrl-C, or SIGINT
//! from outside: exit 130).

use peg_hosts::state::Committed;
use peg_supervisor::game::{InProcess, Observer};
use peg_supervisor::referee::{Action, Tick};
use peg_supervisor::{Outcome, result::KindRecord};
use peg_world::scenario::AgentRole;
use peg_world::{Cell, ObstacleType, Region, Scenario, TerrainView};
use ratatui::Frame;
use ratatui::layout::{Constraint, Direction, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Paragraph};
use std::collections::HashSet;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Set by the SIGINT/SIGTERM handler while watching.
static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// One agent as the view shows it.
#[derive(Debug, Clone)]
pub struct AgentView {
    pub role: AgentRole,
    pub position: Cell,
    pub destination: Option<Cell>,
    pub path: Vec<Cell>,
    pub moves: u32,
    pub violations: u32,
    pub kind: String,
    pub p50_us: f64,
    pub p99_us: f64,
}

/// Everything one frame draws.
#[derive(Debug, Clone)]
pub struct WatchState<'t> {
    pub view: TerrainView<'t>,
    pub label: String,
    pub mode: String,
    pub seed: u64,
    pub max_ticks: u32,
    pub tick: u32,
    pub agents: Vec<AgentView>,
    pub outcome: Option<Outcome>,
    /// Whether violations, step kinds and decision times are known (an
    /// in-process game); a watched game's states carry cells only.
    pub counts: bool,
}

impl<'t> WatchState<'t> {
    pub fn new(view: TerrainView<'t>, s: &Scenario, label: &str) -> Self {
        let agents = s
            .game_agents()
            .unwrap_or_default()
            .into_iter()
            .map(|a| AgentView {
                role: a.role,
                position: a.start,
                destination: a.destination,
                path: vec![a.start],
                moves: 0,
                violations: 0,
                kind: "-".into(),
                p50_us: 0.0,
                p99_us: 0.0,
            })
            .collect();
        WatchState {
            view,
            label: label.to_string(),
            mode: s.mode.name().into(),
            seed: s.seed,
            max_ticks: s.max_ticks,
            tick: 0,
            agents,
            outcome: None,
            counts: true,
        }
    }

    /// Takes in a committed state of a watched game: the cells, the tick
    /// and the outcome. Ticks it skipped leave gaps in the paths.
    pub fn place(&mut self, c: &Committed) {
        self.counts = false;
        self.tick = c.tick;
        self.outcome = c.outcome;
        for &(role, cell) in &c.cells {
            let Some(v) = self.agents.iter_mut().find(|v| v.role == role) else {
                continue;
            };
            if v.position != cell {
                v.moves += 1;
            }
            v.position = cell;
            if v.path.last() != Some(&cell) {
                v.path.push(cell);
            }
        }
    }

    /// Takes in a tick the referee applied.
    pub fn update(&mut self, tick: &Tick) {
        self.tick = tick.tick;
        self.outcome = tick.outcome;
        for a in tick.agents() {
            let Some(v) = self.agents.iter_mut().find(|v| v.role == a.role) else {
                continue;
            };
            v.position = a.position;
            if v.path.last() != Some(&a.position) {
                v.path.push(a.position);
            }
            let kind = match a.action {
                Action::Pause => KindRecord::Pause,
                Action::Missed => KindRecord::Missed,
                Action::Refused { .. } => KindRecord::Refused,
                Action::NoMove { kind } | Action::Rejected { kind, .. } => kind.into(),
                Action::Moved {
                    kind, violations, ..
                } => {
                    v.moves += 1;
                    v.violations += violations;
                    kind.into()
                }
            };
            v.kind = serde_json::to_value(kind)
                .ok()
                .and_then(|k| k.as_str().map(str::to_string))
                .unwrap_or_default();
        }
    }
}

fn role_color(r: AgentRole) -> Color {
    match r {
        AgentRole::Rover => Color::Rgb(255, 140, 0),
        AgentRole::Evader => Color::Rgb(255, 225, 0),
        AgentRole::Pursuer => Color::Rgb(235, 30, 35),
    }
}

fn role_tag(r: AgentRole) -> &'static str {
    match r {
        AgentRole::Rover => "RO",
        AgentRole::Evader => "EV",
        AgentRole::Pursuer => "PU",
    }
}

/// Height to a background colour: green low, brown high (as the maps).
fn height_color(h: f32) -> Color {
    let stops: [(f32, [f32; 3]); 4] = [
        (0.0, [38.0, 115.0, 66.0]),
        (0.4, [200.0, 200.0, 120.0]),
        (0.7, [160.0, 110.0, 60.0]),
        (1.0, [235.0, 235.0, 235.0]),
    ];
    let h = h.clamp(0.0, 1.0);
    let i = stops.iter().rposition(|s| s.0 <= h).unwrap_or(0).min(2);
    let (a, b) = (stops[i], stops[i + 1]);
    let t = (h - a.0) / (b.0 - a.0);
    let c = |k: usize| (a.1[k] + (b.1[k] - a.1[k]) * t) as u8;
    Color::Rgb(c(0), c(1), c(2))
}

/// The map of the area around the agents: each screen cell pair shows
/// `k x k` terrain cells (k as small as fits), centred between the agents.
fn draw_map(f: &mut Frame<'_>, area: Rect, s: &WatchState<'_>) {
    let block = Block::default().borders(Borders::ALL).title(" map ");
    let inner = block.inner(area);
    f.render_widget(block, area);
    let cols = i32::from(inner.width / 2).max(1);
    let rows = i32::from(inner.height).max(1);
    let (mut x0, mut y0, mut x1, mut y1) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
    for a in &s.agents {
        x0 = x0.min(a.position.x);
        x1 = x1.max(a.position.x);
        y0 = y0.min(a.position.y);
        y1 = y1.max(a.position.y);
    }
    if x0 > x1 {
        return;
    }
    let margin = 10;
    let (bw, bh) = (x1 - x0 + 1 + 2 * margin, y1 - y0 + 1 + 2 * margin);
    let k = ((bw + cols - 1) / cols).max((bh + rows - 1) / rows).max(1);
    let (cx, cy) = ((x0 + x1) / 2, (y0 + y1) / 2);
    // South-west corner of the view, in cells.
    let vx0 = cx - cols * k / 2;
    let vy0 = cy - rows * k / 2;
    let block_of = |c: Cell| ((c.x - vx0).div_euclid(k), (c.y - vy0).div_euclid(k));
    let mut trails: Vec<(HashSet<(i32, i32)>, Color)> = Vec::new();
    for a in &s.agents {
        trails.push((
            a.path.iter().map(|&c| block_of(c)).collect(),
            role_color(a.role),
        ));
    }
    let view = s.view;
    let buf = f.buffer_mut();
    for row in 0..rows {
        // Screen row 0 is the north edge.
        let by = rows - 1 - row;
        for col in 0..cols {
            let bx = col;
            let cell = Cell::new(vx0 + bx * k + k / 2, vy0 + by * k + k / 2);
            let (text, style) = if !view.contains(cell) {
                ("  ", Style::default().bg(Color::Rgb(30, 30, 30)))
            } else {
                // Blocks of k x k cells show their centre cell (a block
                // "with any obstacle" would fill the map with them).
                let obst = view.obstacle(cell);
                let bg = height_color(view.height_at(cell));
                match (obst, view.region(cell)) {
                    (Some(ObstacleType::Type1), _) => {
                        ("()", Style::default().fg(Color::Rgb(0, 120, 255)).bg(bg))
                    }
                    (Some(_), _) => ("[]", Style::default().fg(Color::Rgb(215, 0, 190)).bg(bg)),
                    (None, Region::NoGo) => (
                        "XX",
                        Style::default()
                            .fg(Color::Rgb(215, 40, 40))
                            .bg(Color::Rgb(62, 56, 62)),
                    ),
                    (None, Region::SlowGo) => {
                        ("//", Style::default().fg(Color::Rgb(70, 45, 20)).bg(bg))
                    }
                    (None, Region::Go) => ("  ", Style::default().bg(bg)),
                }
            };
            let mut text = text.to_string();
            let mut style = style;
            for (t, c) in &trails {
                if t.contains(&(bx, by)) {
                    text = "<>".into();
                    style = style.fg(*c).add_modifier(Modifier::BOLD);
                }
            }
            for a in &s.agents {
                if let Some(d) = a.destination
                    && block_of(d) == (bx, by)
                {
                    text = "**".into();
                    style = Style::default()
                        .fg(role_color(a.role))
                        .bg(Color::Black)
                        .add_modifier(Modifier::BOLD);
                }
            }
            for a in &s.agents {
                if block_of(a.position) == (bx, by) {
                    text = role_tag(a.role).into();
                    style = Style::default()
                        .fg(Color::Black)
                        .bg(role_color(a.role))
                        .add_modifier(Modifier::BOLD);
                }
            }
            let (x, y) = (inner.x + (col * 2) as u16, inner.y + row as u16);
            buf.set_string(x, y, text, style);
        }
    }
    let note = format!(
        " {} cell{} per char pair{}, SW corner ({vx0}, {vy0}) ",
        if k == 1 {
            "1".to_string()
        } else {
            format!("{k}x{k}")
        },
        if k == 1 { "" } else { "s" },
        if k == 1 { "" } else { " (centre cell shown)" }
    );
    let y = area.y + area.height.saturating_sub(1);
    buf.set_string(area.x + 2, y, note, Style::default());
}

fn draw_panel(f: &mut Frame<'_>, area: Rect, s: &WatchState<'_>) {
    let bold = Style::default().add_modifier(Modifier::BOLD);
    let mut lines = vec![
        Line::from(Span::styled(s.label.clone(), bold)),
        Line::from(format!("mode {}, seed {}", s.mode, s.seed)),
        Line::from(""),
        Line::from(vec![
            Span::styled("tick ", bold),
            Span::raw(format!("{} / {}", s.tick, s.max_ticks)),
        ]),
    ];
    if let [a, b] = s.agents.as_slice() {
        let (dx, dy) = (a.position.x - b.position.x, a.position.y - b.position.y);
        lines.push(Line::from(format!(
            "distance {:.1} cells (chebyshev {})",
            f64::from(dx * dx + dy * dy).sqrt(),
            dx.abs().max(dy.abs())
        )));
    }
    for a in &s.agents {
        lines.push(Line::from(""));
        lines.push(Line::from(Span::styled(
            format!(" {} ", a.role.name()),
            Style::default()
                .fg(Color::Black)
                .bg(role_color(a.role))
                .add_modifier(Modifier::BOLD),
        )));
        lines.push(Line::from(format!(
            "  cell ({}, {})",
            a.position.x, a.position.y
        )));
        if let Some(d) = a.destination {
            lines.push(Line::from(format!("  destination ({}, {})", d.x, d.y)));
        }
        if !s.counts {
            lines.push(Line::from(format!("  moves seen {}", a.moves)));
            continue;
        }
        lines.push(Line::from(format!(
            "  moves {}  violations {}",
            a.moves, a.violations
        )));
        lines.push(Line::from(format!("  last step {}", a.kind)));
        lines.push(Line::from(format!(
            "  decision p50 {:.1} us, p99 {:.1} us",
            a.p50_us, a.p99_us
        )));
    }
    if !s.counts {
        lines.push(Line::from(""));
        lines.push(Line::from("watching: cells from the game's state"));
    }
    lines.push(Line::from(""));
    if let Some(o) = s.outcome {
        lines.push(Line::from(Span::styled(
            format!("game over: {} after {} ticks", o.name(), s.tick),
            bold,
        )));
    }
    lines.push(Line::from("q, Esc or Ctrl-C: stop"));
    lines.push(Line::from(""));
    lines.push(Line::from("EV PU RO agent   <> path   ** destination"));
    lines.push(Line::from("// slow-go   XX no-go   () [] obstacles"));
    let p = Paragraph::new(lines).block(Block::default().borders(Borders::ALL).title(" peg "));
    f.render_widget(p, area);
}

/// Draws one frame: the map on the left, the panel on the right.
pub fn draw(f: &mut Frame<'_>, s: &WatchState<'_>) {
    let chunks = Layout::default()
        .direction(Direction::Horizontal)
        .constraints([Constraint::Min(20), Constraint::Length(44)])
        .split(f.area());
    draw_map(f, chunks[0], s);
    draw_panel(f, chunks[1], s);
}

type Term = ratatui::Terminal<ratatui::backend::CrosstermBackend<std::io::Stdout>>;

/// Puts the terminal back as it was (idempotent).
fn restore() {
    let _ = crossterm::terminal::disable_raw_mode();
    let _ = crossterm::execute!(
        std::io::stdout(),
        crossterm::terminal::LeaveAlternateScreen,
        crossterm::cursor::Show
    );
}

/// The live view of a game; inactive (draws nothing) without `--watch`.
pub struct Watch<'t> {
    term: Option<Term>,
    state: WatchState<'t>,
    last_draw: Option<Instant>,
}

impl<'t> Watch<'t> {
    /// No view.
    pub fn off(view: TerrainView<'t>, s: &Scenario, label: &str) -> Self {
        Watch {
            term: None,
            state: WatchState::new(view, s, label),
            last_draw: None,
        }
    }

    /// Takes over the terminal (alternate screen, raw mode). Refuses when
    /// standard output is not a terminal, naming `who` asked and what to
    /// do instead (`otherwise`).
    pub fn start(
        view: TerrainView<'t>,
        s: &Scenario,
        label: &str,
        who: &str,
        otherwise: &str,
    ) -> anyhow::Result<Self> {
        if !std::io::stdout().is_terminal() {
            anyhow::bail!(
                "{who}: standard output is not a terminal; run it in a terminal, or {otherwise}"
            );
        }
        let prev = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            restore();
            prev(info);
        }));
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        unsafe {
            libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
            libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
        }
        crossterm::terminal::enable_raw_mode()?;
        crossterm::execute!(
            std::io::stdout(),
            crossterm::terminal::EnterAlternateScreen,
            crossterm::cursor::Hide
        )?;
        let term =
            ratatui::Terminal::new(ratatui::backend::CrosstermBackend::new(std::io::stdout()));
        let term = match term {
            Ok(t) => t,
            Err(e) => {
                restore();
                return Err(e.into());
            }
        };
        let mut w = Watch {
            term: Some(term),
            state: WatchState::new(view, s, label),
            last_draw: None,
        };
        w.redraw();
        Ok(w)
    }

    /// Redraws at most every 30 ms (a terminal cannot show more), and
    /// always the `last` frame of a game.
    fn redraw_due(&mut self, last: bool) {
        let due = self
            .last_draw
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(30));
        if due || last {
            self.redraw();
        }
    }

    fn redraw(&mut self) {
        if let Some(t) = &mut self.term {
            let s = &self.state;
            let _ = t.draw(|f| draw(f, s));
            self.last_draw = Some(Instant::now());
        }
    }

    /// Draws a committed state of a watched game (at most every 30 ms,
    /// and the last one). Returns whether the user asked to stop.
    pub fn show(&mut self, c: &Committed) -> bool {
        self.state.place(c);
        self.redraw_due(c.outcome.is_some());
        self.stop_requested()
    }

    /// True when the user asked to stop (key or signal); drains key events.
    pub fn stop_requested(&self) -> bool {
        use crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
        if STOP.load(Ordering::SeqCst) {
            return true;
        }
        while let Ok(true) = event::poll(Duration::ZERO) {
            if let Ok(Event::Key(k)) = event::read()
                && k.kind != KeyEventKind::Release
            {
                let ctrl_c =
                    k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL);
                if ctrl_c || matches!(k.code, KeyCode::Char('q') | KeyCode::Esc) {
                    return true;
                }
            }
        }
        false
    }

    /// The game is over: the last frame stays a moment (a key skips it),
    /// then the terminal is restored.
    pub fn finish(&mut self) {
        if self.term.is_none() {
            return;
        }
        self.redraw();
        let until = Instant::now() + Duration::from_millis(1500);
        while Instant::now() < until {
            if let Ok(true) = crossterm::event::poll(Duration::from_millis(50)) {
                let _ = crossterm::event::read();
                break;
            }
            if STOP.load(Ordering::SeqCst) {
                break;
            }
        }
        self.term = None;
        restore();
    }
}

impl Drop for Watch<'_> {
    fn drop(&mut self) {
        if self.term.take().is_some() {
            restore();
        }
    }
}

impl Observer for Watch<'_> {
    fn after_tick(&mut self, tick: &Tick, host: &mut InProcess<'_>) {
        if self.term.is_none() {
            return;
        }
        self.state.update(tick);
        for a in &mut self.state.agents {
            if let Some(t) = host.timing(a.role) {
                let d = t.summary();
                a.p50_us = d.p50;
                a.p99_us = d.p99;
            }
        }
        self.redraw_due(tick.outcome.is_some());
        if self.stop_requested() {
            self.term = None;
            restore();
            eprintln!("peg run --watch: stopped at tick {}", tick.tick);
            std::process::exit(130);
        }
    }
}

/// Two observers of one game, in order.
pub struct Both<'a, A, B>(pub &'a mut A, pub &'a mut B);

impl<A: Observer, B: Observer> Observer for Both<'_, A, B> {
    fn before_tick(&mut self, tick: u32, host: &mut InProcess<'_>) {
        self.0.before_tick(tick, host);
        self.1.before_tick(tick, host);
    }
    fn after_tick(&mut self, tick: &Tick, host: &mut InProcess<'_>) {
        self.0.after_tick(tick, host);
        self.1.after_tick(tick, host);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::backend::TestBackend;

    fn text(buf: &ratatui::buffer::Buffer) -> String {
        let mut s = String::new();
        for y in 0..buf.area.height {
            for x in 0..buf.area.width {
                s.push_str(buf[(x, y)].symbol());
            }
            s.push('\n');
        }
        s
    }

    #[test]
    fn a_frame_shows_agents_paths_and_status() {
        let sc = Scenario {
            max_ticks: 30,
            ..Scenario::default()
        };
        let terrain = peg_world::build_terrain(&sc, "test").unwrap();
        let mut state = WatchState::new(terrain.view(), &sc, "preset `default`");
        let opts = peg_supervisor::GameOptions::default();
        struct Feed<'s, 't>(&'s mut WatchState<'t>);
        impl Observer for Feed<'_, '_> {
            fn after_tick(&mut self, tick: &Tick, _: &mut InProcess<'_>) {
                self.0.update(tick);
            }
        }
        let report =
            peg_supervisor::play(&sc, &terrain, "test", &opts, &mut Feed(&mut state)).unwrap();
        assert_eq!(state.tick, report.result.ticks);
        let mut term = ratatui::Terminal::new(TestBackend::new(140, 40)).unwrap();
        term.draw(|f| draw(f, &state)).unwrap();
        let screen = text(term.backend().buffer());
        assert!(screen.contains("tick 30 / 30"), "{screen}");
        assert!(screen.contains("EV") && screen.contains("PU"), "{screen}");
        assert!(screen.contains("<>"), "paths: {screen}");
        assert!(screen.contains("evader") && screen.contains("pursuer"));
        assert!(
            screen.contains("game over: timeout after 30 ticks"),
            "{screen}"
        );
        assert!(screen.contains("decision p50"));
        let ev = &state.agents[0];
        assert!(screen.contains(&format!("cell ({}, {})", ev.position.x, ev.position.y)));
        // Colours: the evader's tag has its role colour behind it.
        let buf = term.backend().buffer();
        let has_ev_bg = buf
            .content()
            .iter()
            .any(|c| c.symbol() == "E" && c.bg == role_color(AgentRole::Evader));
        assert!(has_ev_bg);
    }
}
