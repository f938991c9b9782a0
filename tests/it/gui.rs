//! The control panel on its own (egui_kittest, no window): every key has a widget, live and
//! restart settings reach the simulation, run controls behave, presets round-trip.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]
#![cfg(feature = "viewer")]

use covtune::app::panel::Panel;
use covtune::app::session::{Action, RunStreams, Session, Sink, Speed};
use covtune_core::preset::{Apply, Group, Kind, Preset, SCHEMA, Value, find};
use covtune_core::track::ControllerKind;
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT as _, Queryable as _};

fn default_preset() -> Preset {
    Preset::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/default.toml"))
        .unwrap()
}

/// The panel driving a session synchronously, as the app's worker would.
struct Rig {
    panel: Panel,
    session: Session,
}

impl Rig {
    fn new() -> Self {
        let preset = default_preset();
        Self {
            panel: Panel::new(preset.clone(), "presets/default.toml"),
            session: Session::new(preset, Sink::None).unwrap(),
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui) {
        self.panel.status = self.session.status();
        for action in self.panel.ui(ui) {
            self.session.apply(action);
        }
    }
}

fn harness(height: f32) -> Harness<'static, Rig> {
    Harness::builder()
        .with_size(egui::vec2(600.0, height))
        .build_ui_state(|ui, rig: &mut Rig| rig.ui(ui), Rig::new())
}

#[test]
fn every_preset_key_has_a_widget_found_by_its_label() {
    // The default preset's controller, tracking_pid: its keys and the shared ones.
    let mut h = harness(6000.0);
    h.run();
    for p in SCHEMA
        .iter()
        .filter(|p| p.applies_to(ControllerKind::TrackingPid))
    {
        let widgets: Vec<_> = h
            .query_all_by_label(p.key)
            .filter(|n| n.accesskit_node().role() != Role::Label)
            .collect();
        assert!(!widgets.is_empty(), "no widget for {}", p.name());
        let role = widgets[0].accesskit_node().role();
        let expected: &[Role] = match p.kind {
            Kind::Float { .. } | Kind::Cutoff { .. } => &[Role::Slider],
            Kind::Bool => &[Role::CheckBox],
            Kind::Int { .. } => &[Role::SpinButton],
            Kind::Choice(_) => &[Role::ComboBox, Role::Button],
            Kind::File => &[Role::TextInput],
        };
        assert!(expected.contains(&role), "{}: {role:?}", p.key);
    }
}

#[test]
fn a_live_gain_reaches_the_controller_at_the_next_tick() {
    let mut h = harness(6000.0);
    h.run();
    for _ in 0..20 {
        h.state_mut().session.apply(Action::Step);
    }
    h.run();
    let run_before = h.state().session.status().run_id;
    let slider = h.get_by_label("Kp_long");
    slider.focus();
    h.run();
    h.key_press(egui::Key::ArrowRight);
    h.run();
    let kp = h
        .state()
        .session
        .sim()
        .scenario()
        .run
        .controller
        .pid
        .long
        .kp;
    assert!(kp > 1.0, "Kp_long moved up: {kp}");
    assert_eq!(
        h.state().panel.edited.settings.run.controller.pid.long.kp,
        kp
    );
    assert_eq!(
        h.state().session.status().run_id,
        run_before,
        "live: no restart"
    );
    // The next tick uses it, with the filter histories reset as upstream's reconfigure does.
    h.state_mut().session.apply(Action::Step);
    let tick = *h.state().session.sim().trace().ticks.last().unwrap();
    assert!(
        (tick.p_long - kp * tick.e_long / 3.414).abs() < 1e-12,
        "{} vs {}",
        tick.p_long,
        kp * tick.e_long / 3.414
    );
}

#[test]
fn a_live_controller_timeout_change_resets_the_filters() {
    // Upstream's reconfigure callback runs configure() for any Pid.cfg key, the timeout too.
    let mut session = Session::new(default_preset(), Sink::None).unwrap();
    for _ in 0..40 {
        session.apply(Action::Step);
    }
    let mut preset = default_preset();
    preset
        .set_from_str("controller.controller_timeout=0.3")
        .unwrap();
    session.apply(Action::Settings(Box::new(preset)));
    session.apply(Action::Step);
    let tick = *session.sim().trace().ticks.last().unwrap();
    let kp = session.sim().scenario().run.controller.pid.long.kp;
    assert!(tick.e_long.abs() > 0.05, "{}", tick.e_long);
    assert!((tick.p_long - kp * tick.e_long / 3.414).abs() < 1e-12);
    assert_eq!(
        session
            .sim()
            .scenario()
            .run
            .controller
            .node
            .controller_timeout,
        0.3
    );
}

#[test]
fn a_restart_setting_restarts_the_run() {
    let mut h = harness(6000.0);
    h.run();
    for _ in 0..10 {
        h.state_mut().session.apply(Action::Step);
    }
    // Let the panel lay out the metrics that appeared before clicking.
    h.run();
    assert!(h.state().session.sim().now_us() > 0);
    let run_before = h.state().session.status().run_id;
    h.get_by_label("track_base_link").click();
    h.run();
    let s = h.state().session.status();
    assert_eq!(s.run_id, run_before + 1);
    assert_eq!(h.state().session.sim().now_us(), 0);
    assert!(
        h.state()
            .session
            .sim()
            .scenario()
            .run
            .controller
            .pid
            .track_base_link
    );
}

/// A value of `p` other than `preset`'s that the preset accepts.
fn another_value(p: &'static covtune_core::preset::Param, preset: &Preset) -> Option<Value> {
    let now = preset.value(p);
    let candidates = match (p.kind, &now) {
        (Kind::Float { min, max, .. }, _) => vec![
            Value::Float(0.5 * (min + max)),
            Value::Float(max),
            Value::Float(min),
        ],
        (Kind::Cutoff { .. }, _) => vec![Value::Float(2.0), Value::Float(-1.0)],
        // min + 1, or min where that is the default (MPPI's retry_attempt_limit).
        (Kind::Int { min, .. }, _) => vec![Value::Int(min + 1), Value::Int(min)],
        (Kind::Bool, Value::Bool(b)) => vec![Value::Bool(!b)],
        (Kind::Choice(options), _) => options
            .iter()
            .map(|o| Value::Text((*o).to_owned()))
            .collect(),
        (Kind::File, _) => vec![Value::Text("assets/maps/room.yaml".to_owned())],
        _ => vec![],
    };
    candidates
        .into_iter()
        .filter(|v| *v != now)
        .find(|v| preset.clone().set(p, v.clone()).is_ok())
}

#[test]
fn every_restart_setting_restarts_the_run_and_every_live_one_does_not() {
    // The session decides from the schema: a change of any restart row is a new run (t = 0,
    // a new recording); a live row's goes to the running simulation (`Sim::reconfigure`,
    // whose reach the core's tests check row by row).
    let base = default_preset();
    let mut wrong = Vec::new();
    for p in SCHEMA {
        let Some(value) = another_value(p, &base) else {
            wrong.push(format!("{}: no other value to try", p.name()));
            continue;
        };
        let mut session = Session::new(base.clone(), Sink::None).unwrap();
        for _ in 0..5 {
            session.apply(Action::Step);
        }
        let (run_before, t_before) = (session.status().run_id, session.sim().now_us());
        let mut changed = base.clone();
        changed.set(p, value).unwrap();
        session.apply(Action::Settings(Box::new(changed.clone())));
        let restarted = session.status().run_id == run_before + 1 && session.sim().now_us() == 0;
        let kept = session.status().run_id == run_before && session.sim().now_us() == t_before;
        let ok = match p.apply {
            Apply::Restart => restarted || session.status().error.is_some(),
            Apply::Live => kept && session.sim().scenario().run == changed.settings.run,
        };
        if !ok {
            wrong.push(format!(
                "{} ({}): restarted {restarted}, kept {kept}, error {:?}",
                p.name(),
                p.apply.label(),
                session.status().error
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn a_setting_without_effect_is_greyed_out_with_its_reason() {
    // On the default differential drive the lateral loop never reaches the command.
    let mut h = harness(6000.0);
    h.run();
    let kp_lat = h.get_by_label("Kp_lat");
    assert!(
        kp_lat.accesskit_node().is_disabled(),
        "Kp_lat is greyed out"
    );
    assert!(!h.get_by_label("Kp_long").accesskit_node().is_disabled());
    let reason = find("controller", "Kp_lat")
        .unwrap()
        .acts_in(&h.state().panel.edited.settings)
        .unwrap_err();
    assert!(reason.contains("holonomic_robot = true"), "{reason}");
    // Turning on the holonomic base makes it act.
    h.get_by_label("holonomic_robot").click();
    h.run();
    h.run();
    assert!(!h.get_by_label("Kp_lat").accesskit_node().is_disabled());
}

#[test]
fn choosing_a_path_tracker_restarts_the_run_and_shows_only_its_settings() {
    let mut h = harness(6000.0);
    h.run();
    for _ in 0..10 {
        h.state_mut().session.apply(Action::Step);
    }
    h.run();
    let run_before = h.state().session.status().run_id;
    assert!(h.query_by_label("Kp_ang").is_some());
    assert!(h.query_by_label("desired_linear_vel").is_none());
    // Pick the kind in its combo box as a user does.
    h.get_by_label("kind").click();
    h.run();
    h.get_by_label("regulated_pure_pursuit").click();
    h.run();
    h.run();
    let s = h.state().session.status();
    assert_eq!(s.run_id, run_before + 1, "the kind is a restart setting");
    assert_eq!(
        h.state().session.sim().scenario().run.controller.kind,
        ControllerKind::RegulatedPurePursuit
    );
    // Its own sliders and the goal checker's; none of tracking_pid's or the other trackers'.
    for shown in ["desired_linear_vel", "lookahead_time", "xy_goal_tolerance"] {
        assert!(h.query_by_label(shown).is_some(), "{shown}");
    }
    for hidden in ["Kp_ang", "target_x_vel", "k_phi", "linear_vel"] {
        assert!(h.query_by_label(hidden).is_none(), "{hidden}");
    }
    // A live slider of the tracker reaches it without a restart.
    for _ in 0..30 {
        h.state_mut().session.apply(Action::Step);
    }
    h.get_by_label("desired_linear_vel").focus();
    h.run();
    h.key_press(egui::Key::ArrowRight);
    h.run();
    let v = h
        .state()
        .session
        .sim()
        .scenario()
        .run
        .trackers
        .rpp
        .desired_linear_vel;
    assert!(v > 0.5, "desired_linear_vel moved up: {v}");
    assert_eq!(h.state().session.status().run_id, run_before + 1);
    h.state_mut().session.apply(Action::Step);
    let tick = *h.state().session.sim().trace().ticks.last().unwrap();
    assert!(tick.mode.is_some() && tick.e_long.is_nan());
    let carrot = *h.state().session.sim().trace().carrot.last().unwrap();
    assert_eq!(carrot.set_speed, v, "the next tick runs at the new speed");
}

#[test]
fn play_pause_step_reset_and_speed_behave() {
    let mut h = harness(800.0);
    h.run();
    h.get_by_label("⏭ Step").click();
    h.run();
    assert_eq!(
        h.state().session.sim().trace().ticks.len(),
        1,
        "exactly one tick"
    );
    h.get_by_label("⏭ Step").click();
    h.run();
    assert_eq!(h.state().session.sim().trace().ticks.len(), 2);

    h.get_by_label("50x").click();
    h.run();
    assert_eq!(h.state().session.speed(), Speed::Times(50.0));
    h.get_by_label("▶ Play").click();
    h.run();
    assert!(h.state().session.is_playing());
    let t0 = h.state().session.sim().now_us();
    let advanced = h.state_mut().session.advance(0.1);
    assert!((advanced - 5.0).abs() < 0.01, "50x for 0.1 s: {advanced}");
    assert!(h.state().session.sim().now_us() > t0);

    h.get_by_label("⏸ Pause").click();
    h.run();
    assert!(!h.state().session.is_playing());
    assert_eq!(
        h.state_mut().session.advance(0.1),
        0.0,
        "paused: no time passes"
    );

    // Keyboard: space plays, space pauses; 1 picks 1x.
    h.key_press(egui::Key::Space);
    h.run();
    assert!(h.state().session.is_playing());
    h.key_press(egui::Key::Space);
    h.run();
    assert!(!h.state().session.is_playing());
    h.key_press(egui::Key::Num1);
    h.run();
    assert_eq!(h.state().session.speed(), Speed::Times(1.0));

    h.get_by_label("⟲ Reset").click();
    h.run();
    assert_eq!(h.state().session.sim().now_us(), 0);
    assert!(h.state().session.sim().trace().ticks.is_empty());
}

#[test]
fn saving_and_loading_a_preset_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.toml");
    let mut h = harness(6000.0);
    h.run();
    h.state_mut().panel.preset_path = path.display().to_string();
    h.get_by_label("coupling_ang_long").click();
    h.run();
    h.get_by_label("Save").click();
    h.run();
    let saved = Preset::load(&path).unwrap();
    assert!(saved.settings.run.controller.pid.coupling_ang_long);
    assert_eq!(saved.settings, h.state().panel.edited.settings);

    // A fresh panel loads it back and the session runs it.
    let mut h = harness(6000.0);
    h.run();
    h.state_mut().panel.preset_path = path.display().to_string();
    h.get_by_label("Load").click();
    h.run();
    assert!(
        h.state()
            .panel
            .edited
            .settings
            .run
            .controller
            .pid
            .coupling_ang_long
    );
    assert!(
        h.state()
            .session
            .sim()
            .scenario()
            .run
            .controller
            .pid
            .coupling_ang_long
    );
    assert_eq!(h.state().panel.edited, {
        let mut p = saved.clone();
        p.source = h.state().panel.edited.source.clone();
        p
    });
}

#[test]
fn reset_button_of_a_widget_restores_the_preset_value() {
    let mut h = harness(6000.0);
    h.run();
    h.get_by_label("coupling_ang_long").click();
    h.run();
    assert!(
        h.state()
            .panel
            .edited
            .settings
            .run
            .controller
            .pid
            .coupling_ang_long
    );
    let coupling = find("controller", "coupling_ang_long").unwrap();
    let resets: Vec<_> = h.query_all_by_label("⟲").collect();
    let pid = |p: &&covtune_core::preset::Param| p.applies_to(ControllerKind::TrackingPid);
    assert_eq!(resets.len(), SCHEMA.iter().filter(pid).count());
    // Rows are shown group by group, each group in schema order.
    let order: Vec<String> = Group::ALL
        .iter()
        .flat_map(|group| SCHEMA.iter().filter(pid).filter(move |p| p.group == *group))
        .map(|p| p.name())
        .collect();
    let row = order.iter().position(|n| *n == coupling.name()).unwrap();
    resets[row].click();
    h.run();
    assert!(
        !h.state()
            .panel
            .edited
            .settings
            .run
            .controller
            .pid
            .coupling_ang_long
    );
    assert!(
        !h.state()
            .session
            .sim()
            .scenario()
            .run
            .controller
            .pid
            .coupling_ang_long
    );
}

#[test]
fn a_refused_setting_is_shown_and_changes_nothing() {
    let mut h = harness(6000.0);
    h.run();
    // Switch the longitudinal cutoff on (2 Hz) ...
    let set = h.query_all_by_label("set").next().unwrap();
    set.click();
    h.run();
    let cutoff = |h: &Harness<'static, Rig>| {
        h.state()
            .panel
            .edited
            .settings
            .run
            .controller
            .pid
            .cutoff_frequency[0]
    };
    assert_eq!(cutoff(&h), Some(2.0));
    assert!(h.state().panel.setting_error.is_none());
    // ... then step it up past half the 20 Hz loop rate: the panel refuses the step and says why.
    h.get_by_role_and_label(Role::Slider, "cutoff_frequency_long")
        .focus();
    h.run();
    for _ in 0..80 {
        h.key_press(egui::Key::ArrowRight);
        h.run();
    }
    let kept = cutoff(&h).unwrap();
    assert!(kept > 2.0 && kept < 10.0, "{kept}");
    let error = h
        .state()
        .panel
        .setting_error
        .clone()
        .expect("an error is shown");
    assert!(
        error.contains("controller.cutoff_frequency_long")
            && error.contains("must be below half of controller.loop_rate (10 Hz)"),
        "{error}"
    );
    assert!(h.query_by_label(&error).is_some(), "the error is on screen");
    // The simulation runs what the panel shows.
    assert_eq!(
        h.state()
            .session
            .sim()
            .scenario()
            .run
            .controller
            .pid
            .cutoff_frequency[0],
        Some(kept)
    );
}

#[test]
fn pinned_runs_each_get_a_coloured_difference_column_and_can_be_unpinned() {
    let mut h = harness(6000.0);
    h.run();
    let mut pinned_lengths = Vec::new();
    // Three pins, 100 ticks apart.
    for _ in 0..3 {
        for _ in 0..100 {
            h.state_mut().session.apply(Action::Step);
        }
        h.run();
        h.get_by_label("📌 Pin this run").click();
        h.run();
        let status = h.state().session.status();
        let last = status.pins.last().expect("pinned");
        assert_eq!(Some(&last.metrics), status.metrics.as_ref());
        pinned_lengths.push(last.metrics.driven_length_m);
    }
    let status = h.state().session.status();
    let names: Vec<_> = status.pins.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["pin 1", "pin 2", "pin 3"]);
    // Each its own colour, as the recording draws it.
    let colours: Vec<_> = status.pins.iter().map(|p| p.colour).collect();
    assert!(colours[0] != colours[1] && colours[1] != colours[2] && colours[0] != colours[2]);
    for _ in 0..100 {
        h.state_mut().session.apply(Action::Step);
    }
    h.state_mut().session.update_metrics();
    h.run();
    // One difference column per pin: the live run against each, signed.
    let live = h.state().session.status().metrics.unwrap().driven_length_m;
    for (k, then) in pinned_lengths.iter().enumerate() {
        assert!(h.query_by_label(&format!("Δ pin {}", k + 1)).is_some());
        let delta = live - then;
        assert!(delta > 0.0);
        assert!(
            h.query_by_label(&format!("{delta:+.4}")).is_some(),
            "pin {}",
            k + 1
        );
    }
    // Unpinning the second leaves the first and the third, and its column goes.
    h.query_all_by_label("✖")
        .nth(1)
        .expect("an unpin button per pin")
        .click();
    h.run();
    let names: Vec<_> = h
        .state()
        .session
        .status()
        .pins
        .iter()
        .map(|p| p.name.clone())
        .collect();
    assert_eq!(names, ["pin 1", "pin 3"]);
    assert!(h.query_by_label("Δ pin 2").is_none());
    // At most MAX_PINS: pinning more drops the oldest.
    for _ in 0..covtune::app::session::MAX_PINS {
        h.state_mut().session.apply(Action::Pin);
    }
    let status = h.state().session.status();
    let names: Vec<_> = status.pins.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["pin 4", "pin 5", "pin 6", "pin 7"]);
}

/// Small image snapshots of the panel (software wgpu adapter; low thresholds).
#[test]
fn control_panel_snapshots() {
    let mut h = harness(640.0);
    h.run();
    h.snapshot("panel_idle");
    for _ in 0..200 {
        h.state_mut().session.apply(Action::Step);
    }
    h.state_mut().session.update_metrics();
    h.get_by_label("📌 Pin this run").click();
    h.run();
    // A second pin 200 ticks later, then the live run 200 more: two coloured Δ columns.
    for _ in 0..200 {
        h.state_mut().session.apply(Action::Step);
    }
    h.get_by_label("📌 Pin this run").click();
    h.run();
    for _ in 0..200 {
        h.state_mut().session.apply(Action::Step);
    }
    h.state_mut().session.update_metrics();
    h.run();
    h.snapshot("panel_with_metrics");
}

#[test]
fn the_worker_runs_the_session_on_its_own_thread() {
    use covtune::app::session::Worker;
    let session = Session::new(default_preset(), Sink::None).unwrap();
    let worker = Worker::spawn(session, Box::new(|| {})).unwrap();
    worker.send(Action::SetSpeed(Speed::Max));
    worker.send(Action::Play);
    let start = std::time::Instant::now();
    while worker.status().sim_time_s < 100.0 && start.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let status = worker.status();
    assert!(status.sim_time_s >= 100.0, "{status:?}");
    assert!(status.playing);
    worker.send(Action::Pause);
    let start = std::time::Instant::now();
    while worker.status().playing && start.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let held = worker.status().sim_time_s;
    std::thread::sleep(std::time::Duration::from_millis(300));
    assert_eq!(worker.status().sim_time_s, held, "paused: the clock holds");
    // Metrics of the run so far arrive without asking.
    assert!(worker.status().metrics.is_some());
}

#[test]
fn what_if_preview_gives_the_final_metrics_of_a_whole_run() {
    use covtune::app::panel::Preview;
    use covtune::app::preview::Previewer;
    let mut preset = default_preset();
    preset.set_from_str("controller.Kp_long=2").unwrap();
    let previewer = Previewer::spawn(Box::new(|| {})).unwrap();
    previewer.request(preset.clone());
    let start = std::time::Instant::now();
    let preview = loop {
        match previewer.latest() {
            Preview::Pending if start.elapsed().as_secs() < 120 => {
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            other => break other,
        }
    };
    let setup = covtune_core::setup::Setup::build(preset, None).unwrap();
    let expected = setup.metrics(&setup.run(&mut |_| {}));
    assert_eq!(preview, Preview::Done(Box::new(expected)));
}

#[test]
fn the_metrics_are_grouped_and_a_turns_start_moves_the_time_cursor() {
    let mut h = harness(6000.0);
    h.run();
    // 15 s of the default run: its first turns (at 0 s and 6.42 s) are done.
    for _ in 0..300 {
        h.state_mut().session.apply(Action::Step);
    }
    h.state_mut().session.update_metrics();
    h.run();
    for group in covtune_core::metrics::MetricGroup::ALL {
        let shown = h.query_all_by_label(group.title()).count();
        assert!(shown >= 1, "{}", group.title());
    }
    let turns = h.state().session.status().metrics.unwrap().turn_list;
    assert!(turns.len() >= 2, "{turns:?}");
    h.get_by_label(&format!("In-place turns ({})", turns.len()))
        .click();
    h.run();
    assert_eq!(h.state().panel.seek_s, None);
    h.get_by_label(&format!("{:.2}", turns[1].start_s)).click();
    h.run();
    assert_eq!(h.state().panel.seek_s, Some(turns[1].start_s));
}

#[test]
fn the_delta_is_an_improvement_in_the_metrics_own_direction() {
    use covtune::app::panel::verdict;
    use covtune_core::metrics::Better;
    assert_eq!(verdict(Better::Lower, -0.1), Some(true));
    assert_eq!(verdict(Better::Lower, 0.1), Some(false));
    assert_eq!(verdict(Better::Higher, 0.1), Some(true));
    assert_eq!(verdict(Better::Higher, -0.1), Some(false));
    assert_eq!(verdict(Better::Neither, 0.1), None);
    assert_eq!(verdict(Better::Lower, 0.0), None);
}

/// The Bode plots next to the cutoff sliders: upstream's fixed filter (all three unset in the
/// default preset) and a 1 Hz cutoff on the longitudinal loop.
#[test]
fn cutoff_sliders_show_their_filters_bode_plots() {
    let mut h = harness(2400.0);
    h.run();
    let p = find("controller", "cutoff_frequency_long").unwrap();
    h.state_mut()
        .panel
        .edited
        .set(p, covtune_core::preset::Value::Float(1.0))
        .unwrap();
    h.run();
    // 1 Hz set: half power at 1 Hz; unset at a 20 Hz loop: c = 1, tan(pi f / 20) = 1, 5 Hz.
    assert!(h.query_by_label("-3 dB, -90° at 1.00 Hz").is_some());
    let fixed = "-3 dB, -90° at 5.00 Hz (upstream's fixed filter: a quarter of the 20 Hz loop)";
    assert_eq!(h.query_all_by_label(fixed).count(), 2);
    h.snapshot("panel_bode");
}

/// Steps the harness frame by frame until `done` holds of the rig (at most five minutes),
/// then runs it to rest. (While background work goes on the panel asks for a repaint every
/// 100 ms, so `run` would not come to rest.)
fn run_until(h: &mut Harness<'static, Rig>, what: &str, done: impl Fn(&Rig) -> bool) {
    let start = std::time::Instant::now();
    while !done(h.state()) {
        assert!(start.elapsed().as_secs() < 300, "{what} did not finish");
        std::thread::sleep(std::time::Duration::from_millis(50));
        h.step();
    }
    h.run();
}

/// The panel's settings with 20 s runs (sweeps and tunes of a few points in a test).
fn with_20_s_runs(h: &mut Harness<'static, Rig>) {
    let max_time = find("sim", "max_time").unwrap();
    h.state_mut()
        .panel
        .edited
        .set(max_time, covtune_core::preset::Value::Float(20.0))
        .unwrap();
}

#[test]
fn a_sweep_runs_in_the_background_and_names_its_best_point() {
    let mut h = harness(820.0);
    h.run();
    with_20_s_runs(&mut h);
    {
        let panel = &mut h.state_mut().panel;
        panel.sweep.two = true;
        panel.sweep.first.count = 2;
        panel.sweep.second.count = 2;
        panel.sweep.objective = covtune_core::metrics::MetricKey::tracking_lag_mean_m;
    }
    h.get_by_label("Sweep").click();
    h.run();
    h.get_by_label("▶ Run sweep").click();
    h.step();
    assert!(h.state().panel.sweep.running() || h.state().panel.sweep.finished.is_some());
    run_until(&mut h, "the sweep", |rig| !rig.panel.sweep.running());
    assert!(
        h.state().panel.sweep.error.is_none(),
        "{:?}",
        h.state().panel.sweep.error
    );
    let finished = h.state().panel.sweep.finished.as_ref().unwrap();
    assert_eq!(finished.results.len(), 4);
    let describe: Vec<String> = (0..4).map(|k| finished.grid.describe(k)).collect();
    // The best point is the one with the smallest lag, as `covtune sweep --objective` finds.
    let lags: Vec<f64> = finished
        .results
        .iter()
        .map(|r| r.metrics.tracking_lag_mean_m)
        .collect();
    let best = (0..4).min_by(|&a, &b| lags[a].total_cmp(&lags[b])).unwrap();
    let text = format!("best: {} gives tracking_lag_mean_m", describe[best]);
    h.run();
    assert!(
        h.query_by_label_contains(&text).is_some(),
        "no label with {text}"
    );
    h.snapshot("panel_sweep");
    // One key: three points on a curve.
    h.state_mut().panel.sweep.two = false;
    h.state_mut().panel.sweep.first.count = 3;
    h.run();
    h.get_by_label("▶ Run sweep").click();
    h.step();
    run_until(&mut h, "the sweep", |rig| !rig.panel.sweep.running());
    let finished = h.state().panel.sweep.finished.as_ref().unwrap();
    assert_eq!(finished.results.len(), 3);
    assert_eq!(finished.grid.axes.len(), 1);
}

#[test]
fn tune_searches_in_the_background_and_apply_sets_the_values_found() {
    let mut h = harness(900.0);
    h.run();
    with_20_s_runs(&mut h);
    {
        let panel = &mut h.state_mut().panel;
        panel.tune.keys = "controller.Kp_long".to_owned();
        panel.tune.evals = 6;
    }
    h.get_by_label("Tune").click();
    h.run();
    h.get_by_label("🎯 Tune").click();
    h.step();
    run_until(&mut h, "the tune", |rig| !rig.panel.tune.running());
    let tune = &h.state().panel.tune;
    assert!(tune.error.is_none(), "{:?}", tune.error);
    let tuned = tune.tuned.as_ref().expect("a result");
    assert!(tuned.evals >= 2 && tuned.evals <= 6, "{}", tuned.evals);
    // The search never ends worse than it started: the start is one of its points.
    assert!(tuned.cost_after <= tuned.cost_before);
    let (param, _, found) = tuned.keys[0];
    assert_eq!(param.name(), "controller.Kp_long");
    h.get_by_label("✔ Apply").click();
    h.run();
    let edited = &h.state().panel.edited;
    assert_eq!(
        edited.value(param),
        covtune_core::preset::Value::Float(found)
    );
    h.snapshot("panel_tune");
}

#[test]
fn live_changes_are_in_the_recording_at_their_times_and_come_back_as_presets() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("live.rrd");
    let file = path.clone();
    let sink = Sink::Streams(Box::new(move |_run| {
        Ok(RunStreams {
            viewer: rerun::RecordingStreamBuilder::new("covtune-test").save(&file)?,
            file: None,
        })
    }));
    let mut session = Session::new(default_preset(), sink).unwrap();
    let mut times = Vec::new();
    for kp in ["3", "4"] {
        for _ in 0..40 {
            session.apply(Action::Step);
        }
        let mut preset = default_preset();
        preset
            .set_from_str(&format!("controller.Kp_long={kp}"))
            .unwrap();
        times.push(session.sim().now_us() as f64 / 1e6);
        session.apply(Action::Settings(Box::new(preset)));
    }
    drop(session);
    let runs = covtune_rerun::read_settings(&path).unwrap();
    let recorded = &runs[0];
    let kp_of = |toml: &str| {
        let preset = Preset::parse(toml, "recorded").unwrap();
        preset.settings.run.controller.pid.long.kp
    };
    assert_eq!(
        kp_of(&recorded.initial),
        default_preset().settings.run.controller.pid.long.kp
    );
    let at: Vec<f64> = recorded.changes.iter().map(|c| c.0).collect();
    assert_eq!(at, times);
    assert!(times[0] > 0.0 && times[1] > times[0]);
    assert_eq!(kp_of(recorded.at(Some(times[0]))), 3.0);
    assert_eq!(kp_of(recorded.at(Some(times[1] - 1e-3))), 3.0);
    assert_eq!(kp_of(recorded.at(None)), 4.0);
    assert_eq!(
        kp_of(recorded.at(Some(0.0))),
        default_preset().settings.run.controller.pid.long.kp
    );
}

#[test]
fn fine_mode_moves_a_tenth_of_the_range_per_slider_width_in_the_logarithm_or_linearly() {
    use covtune::app::panel::{FINE_SHARE, SLIDER_WIDTH, fine_drag};
    let w = SLIDER_WIDTH;
    // Kp_ang's range [0, 10], logarithmic from 1e-3: four decades. A drag of a tenth of the
    // width moves FINE_SHARE / 10 of them: 0.04 decades, a factor 10^0.04.
    let ratio = fine_drag(1.0, w / 10.0, (0.0, 10.0), true) / 1.0;
    assert!(
        (ratio - 10f64.powf(4.0 * FINE_SHARE / 10.0)).abs() < 1e-9,
        "{ratio}"
    );
    // The same drag back returns to the start; linear ranges move by a share of their width.
    let back = fine_drag(
        fine_drag(1.0, w / 10.0, (0.0, 10.0), true),
        -w / 10.0,
        (0.0, 10.0),
        true,
    );
    assert!((back - 1.0).abs() < 1e-12);
    assert!((fine_drag(2.0, w / 2.0, (0.0, 5.0), false) - (2.0 + 0.05 * 5.0)).abs() < 1e-12);
    // Clamped to the range.
    assert_eq!(fine_drag(9.9, 10.0 * w, (0.0, 10.0), true), 10.0);
    assert_eq!(fine_drag(0.1, -10.0 * w, (0.0, 5.0), false), 0.0);
}

#[test]
fn a_shift_drag_on_a_slider_moves_its_value_by_the_fine_share_from_where_it_was() {
    let drag = |shift: bool| {
        // Pressed where the pointer is, a plain slider would jump there; in fine mode it moves
        // from its value by the drag alone.
        let mut h = harness(6000.0);
        h.run();
        let rect = h.get_by_label("Kp_ang").rect();
        let (y, x0) = (rect.center().y, rect.center().x);
        let modifiers = if shift {
            egui::Modifiers::SHIFT
        } else {
            egui::Modifiers::NONE
        };
        let at = |x: f32| egui::Event::PointerMoved(egui::pos2(x, y));
        let button = |x: f32, pressed: bool| egui::Event::PointerButton {
            pos: egui::pos2(x, y),
            button: egui::PointerButton::Primary,
            pressed,
            modifiers,
        };
        let before = h.state().panel.edited.settings.run.controller.pid.ang.kp;
        h.input_mut()
            .events
            .push(egui::Event::ModifiersChanged(modifiers));
        h.input_mut().events.push(at(x0));
        h.input_mut().events.push(button(x0, true));
        h.run();
        for step in 1..=4 {
            h.input_mut()
                .events
                .push(egui::Event::ModifiersChanged(modifiers));
            h.input_mut().events.push(at(x0 + 11.0 * step as f32));
            h.run();
        }
        h.input_mut().events.push(button(x0 + 44.0, false));
        h.run();
        (
            before,
            h.state().panel.edited.settings.run.controller.pid.ang.kp,
        )
    };
    let (before, fine) = drag(true);
    // 44 points with Shift: a factor 10^(4 decades * 0.1 * 44 / width), wherever the press
    // landed.
    let expected =
        before * 10f64.powf(4.0 * 0.1 * 44.0 / f64::from(covtune::app::panel::SLIDER_WIDTH));
    assert!(
        (fine - expected).abs() < 1e-9 * expected,
        "{before} -> {fine}, expected {expected}"
    );
}

#[test]
fn the_settings_columns_line_up_across_groups() {
    // Each group is its own grid; the name and value columns take the widest cell of any
    // group, so every row's slider, reset button and tag start at the same x.
    for kind in ["tracking_pid", "regulated_pure_pursuit", "graceful", "mppi"] {
        let mut preset = default_preset();
        preset
            .set_from_str(&format!("controller.kind={kind}"))
            .unwrap();
        let mut h = Harness::builder()
            .with_size(egui::vec2(900.0, 8000.0))
            .build_ui_state(
                |ui, rig: &mut Rig| rig.ui(ui),
                Rig {
                    panel: Panel::new(preset.clone(), "presets/default.toml"),
                    session: Session::new(preset, Sink::None).unwrap(),
                },
            );
        // The first frame measures the widest cells, the next lays every grid out with them.
        h.run();
        h.run();
        let resets: Vec<f32> = h.query_all_by_label("⟲").map(|n| n.rect().min.x).collect();
        let shown = SCHEMA
            .iter()
            .filter(|p| p.applies_to(h.state().panel.edited.settings.run.controller.kind))
            .count();
        assert_eq!(resets.len(), shown, "{kind}");
        let (lo, hi) = resets
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), x| {
                (a.min(*x), b.max(*x))
            });
        assert!(hi - lo < 0.5, "{kind}: reset buttons from x {lo} to {hi}");
        // The sliders start at one x too.
        let sliders: Vec<f32> = SCHEMA
            .iter()
            .filter(|p| p.applies_to(h.state().panel.edited.settings.run.controller.kind))
            .filter(|p| matches!(p.kind, Kind::Float { .. }))
            .map(|p| h.get_by_label(p.key).rect().min.x)
            .collect();
        let first = sliders[0];
        assert!(
            sliders.iter().all(|x| (x - first).abs() < 0.5),
            "{kind}: {sliders:?}"
        );
    }
}

#[test]
fn the_view_panel_shows_each_runs_settings_marks_differences_and_tunes_from_a_run() {
    use covtune::app::view::ViewPanel;
    use covtune::replay::Replay;
    let run = |file: &str, kp: &str, note: Option<&str>| {
        let mut preset = default_preset();
        preset
            .set_from_str(&format!("controller.Kp_long={kp}"))
            .unwrap();
        Replay {
            file: file.into(),
            run: String::new(),
            note: note.map(str::to_owned),
            preset,
            changes: 0,
            metrics: Some("| metric | value |\n| completion_time_s | 12.5 |".to_owned()),
        }
    };
    let replays = vec![
        run("a.rrd", "1.5", None),
        run("b.rrd", "2.5", Some("written by covtune 0.0.9")),
    ];
    let mut h = Harness::builder()
        .with_size(egui::vec2(600.0, 2000.0))
        .build_ui_state(
            |ui, state: &mut (ViewPanel, Option<Vec<String>>)| {
                if let Some(args) = state.0.ui(ui) {
                    state.1 = Some(args);
                }
            },
            (ViewPanel::new(replays), None),
        );
    h.run();
    assert!(h.query_by_label("≠ controller.Kp_long").is_some());
    assert!(h.query_by_label("1.5 1/s").is_some() && h.query_by_label("2.5 1/s").is_some());
    assert!(h.query_by_label("note: written by covtune 0.0.9").is_some());
    // No time cursor yet: only "from the end"; it asks for the app on b's settings.
    let ends: Vec<_> = h.query_all_by_label("Tune from the end").collect();
    assert_eq!(ends.len(), 2);
    ends[1].click();
    h.run();
    assert_eq!(
        h.state().1.as_deref(),
        Some(["gui", "--from", "b.rrd"].map(str::to_owned).as_slice())
    );
    h.state_mut().0.cursor_s = Some(42.0);
    h.run();
    h.query_all_by_label("Tune from t = 42.0 s")
        .next()
        .unwrap()
        .click();
    h.run();
    assert_eq!(
        h.state().1.as_deref(),
        Some(
            ["gui", "--from", "a.rrd", "--at", "42"]
                .map(str::to_owned)
                .as_slice()
        )
    );
}

#[test]
fn the_plot_window_buttons_set_the_sessions_window_without_a_restart() {
    use covtune_rerun::PlotWindow;
    let mut h = harness(800.0);
    h.run();
    assert_eq!(h.state().session.plot_window(), PlotWindow::Last2min);
    let run = h.state().session.status().run_id;
    for (label, window) in [
        ("last 30 s", PlotWindow::Last30s),
        ("whole run", PlotWindow::WholeRun),
        ("last 2 min", PlotWindow::Last2min),
    ] {
        h.get_by_label(label).click();
        h.run();
        assert_eq!(h.state().session.plot_window(), window, "{label}");
        assert_eq!(h.state().session.status().plot_window, window);
    }
    assert_eq!(h.state().session.status().run_id, run, "no restart");
}

/// The measured speed's samples (time \[s\], value \[m/s\]) in recorded messages.
fn measured_speed(msgs: Vec<rerun::log::LogMsg>) -> Vec<(f64, f64)> {
    let component = rerun::Scalars::descriptor_scalars().component;
    let mut samples = Vec::new();
    for msg in msgs {
        let rerun::log::LogMsg::ArrowMsg(store, arrow) = msg else {
            continue;
        };
        if !store.is_recording() {
            continue;
        }
        let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).unwrap();
        if chunk.is_static() || chunk.entity_path().to_string() != "/plots/linear_velocity/measured"
        {
            continue;
        }
        let times: Vec<i64> = chunk
            .timelines()
            .values()
            .next()
            .unwrap()
            .times_raw()
            .to_vec();
        let values: Vec<f64> = chunk
            .iter_slices::<f64>(component)
            .flatten()
            .copied()
            .collect();
        samples.extend(times.iter().map(|&ns| ns as f64 * 1e-9).zip(values));
    }
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    samples
}

/// A sink for one run whose viewer and file streams record into memory; their messages.
fn viewer_and_file_in_memory() -> (
    Sink,
    rerun::sink::MemorySinkStorage,
    rerun::sink::MemorySinkStorage,
) {
    let (viewer, viewer_msgs) = rerun::RecordingStreamBuilder::new("covtune-test")
        .memory()
        .unwrap();
    let (file, file_msgs) = rerun::RecordingStreamBuilder::new("covtune-test")
        .memory()
        .unwrap();
    let streams = std::sync::Mutex::new(Some(RunStreams {
        viewer,
        file: Some(file),
    }));
    let sink = Sink::Streams(Box::new(move |_run| {
        Ok(streams.lock().unwrap().take().expect("one run"))
    }));
    (sink, viewer_msgs, file_msgs)
}

#[test]
fn above_10x_the_viewer_gets_each_series_thinned_to_its_extremes_and_the_file_every_tick() {
    use covtune::app::session::{BUCKETS_PER_WINDOW, THIN_ABOVE_SPEED};
    for factor in [5.0, THIN_ABOVE_SPEED, 50.0] {
        let (sink, viewer_msgs, file_msgs) = viewer_and_file_in_memory();
        let mut session = Session::new(default_preset(), sink).unwrap();
        session.apply(Action::SetSpeed(Speed::Times(factor)));
        session.apply(Action::Play);
        // Two seconds of wall time in steps, as the worker would.
        for _ in 0..8 {
            session.advance(0.25);
            session.flush();
        }
        let ticks = session.sim().trace().ticks.len();
        let bucket_s = session.thinning_s();
        let (shown, kept) = (
            measured_speed(viewer_msgs.take()),
            measured_speed(file_msgs.take()),
        );
        assert_eq!(kept.len(), ticks, "{factor}x: the file has every tick");
        let max = |s: &[(f64, f64)]| s.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let min = |s: &[(f64, f64)]| s.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        if factor <= THIN_ABOVE_SPEED {
            assert_eq!(bucket_s, 0.0);
            assert_eq!(shown, kept, "{factor}x: not thinned");
            continue;
        }
        // 2 min in BUCKETS_PER_WINDOW buckets; at most two samples in each bucket of each
        // flushed batch (a bucket cut by a flush may have two on each side).
        assert!((bucket_s - 120.0 / BUCKETS_PER_WINDOW).abs() < 1e-12);
        let end_s = session.sim().now_us() as f64 / 1e6;
        let bound = 2 * ((end_s / bucket_s).ceil() as usize + 8);
        assert!(shown.len() <= bound, "{factor}x: {} > {bound}", shown.len());
        assert!(
            shown.len() < kept.len() / 2,
            "{factor}x: {} of {}",
            shown.len(),
            kept.len()
        );
        // Every sample shown is one of the run's, and the extremes are kept.
        assert!(shown.iter().all(|s| kept.contains(s)));
        assert_eq!((min(&shown), max(&shown)), (min(&kept), max(&kept)));
    }
}

/// Entity paths in recorded messages, and whether each has temporal rows.
fn entity_paths(msgs: Vec<rerun::log::LogMsg>) -> std::collections::BTreeMap<String, bool> {
    let mut paths = std::collections::BTreeMap::new();
    for msg in msgs {
        let rerun::log::LogMsg::ArrowMsg(store, arrow) = msg else {
            continue;
        };
        if store.is_recording() {
            let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).unwrap();
            *paths.entry(chunk.entity_path().to_string()).or_default() |= !chunk.is_static();
        }
    }
    paths
}

#[test]
fn the_viewer_gets_the_map_as_it_is_now_and_the_file_with_its_history() {
    let (sink, viewer_msgs, file_msgs) = viewer_and_file_in_memory();
    let mut session = Session::new(default_preset(), sink).unwrap();
    session.apply(Action::SetSpeed(Speed::Times(10.0)));
    session.apply(Action::Play);
    for _ in 0..4 {
        session.advance(0.5);
        session.flush();
    }
    let (shown, kept) = (
        entity_paths(viewer_msgs.take()),
        entity_paths(file_msgs.take()),
    );
    let under = |paths: &std::collections::BTreeMap<String, bool>, prefix: &str| {
        paths
            .iter()
            .filter(|(p, _)| p.starts_with(prefix))
            .map(|(p, temporal)| (p.clone(), *temporal))
            .collect::<Vec<_>>()
    };
    // The viewer: one static swath image, static trail groups.
    assert_eq!(shown.get("/world/swath"), Some(&false));
    assert!(under(&shown, "/world/swath/").is_empty());
    let trail = under(&shown, "/world/trail/");
    assert!(!trail.is_empty() && trail.iter().all(|(_, temporal)| !temporal));
    // The file: swath and trail strips on the timeline.
    assert!(!kept.contains_key("/world/swath"));
    for prefix in ["/world/swath/", "/world/trail/"] {
        let pieces = under(&kept, prefix);
        assert!(
            !pieces.is_empty() && pieces.iter().all(|(_, temporal)| *temporal),
            "{prefix}"
        );
    }
}

#[test]
fn the_thinning_bucket_follows_the_speed_and_the_plot_window() {
    use covtune::app::session::BUCKETS_PER_WINDOW;
    use covtune_rerun::PlotWindow;
    let mut session = Session::new(default_preset(), Sink::None).unwrap();
    for (speed, window, expected) in [
        (Speed::Times(1.0), PlotWindow::Last30s, 0.0),
        (Speed::Times(10.0), PlotWindow::WholeRun, 0.0),
        (
            Speed::Times(50.0),
            PlotWindow::Last30s,
            30.0 / BUCKETS_PER_WINDOW,
        ),
        (Speed::Max, PlotWindow::Last2min, 120.0 / BUCKETS_PER_WINDOW),
    ] {
        session.apply(Action::SetSpeed(speed));
        session.apply(Action::SetPlotWindow(window));
        assert_eq!(session.thinning_s(), expected, "{speed:?} {window}");
    }
    // The whole run: the planned duration (the default path is longer than 2 min).
    session.apply(Action::SetSpeed(Speed::Times(50.0)));
    session.apply(Action::SetPlotWindow(PlotWindow::WholeRun));
    let planned = session.status().planned_s;
    assert!(planned > 120.0);
    assert_eq!(session.thinning_s(), planned / BUCKETS_PER_WINDOW);
}

#[test]
fn bode_plots_scrolled_out_of_sight_are_not_built_and_nothing_below_them_moves() {
    let builds = |h: &Harness<'static, Rig>| h.state().panel.bode_builds;
    let below = |h: &Harness<'static, Rig>| h.get_by_label("velocity_feedforward").rect();
    // Tall enough for everything: the three loops' plots are built every frame (a frame may
    // take more than one pass of the UI).
    let mut tall = harness(6000.0);
    tall.run();
    let first = below(&tall);
    for frame in 1..=4 {
        let before = builds(&tall);
        tall.step();
        assert!(builds(&tall) >= before + 3, "frame {frame}");
    }
    assert_eq!(below(&tall), first);
    // 800 points tall: the cutoffs are far below the fold. The first pass builds them (to
    // learn their size); later frames only keep their space, and the rows below stay put.
    let mut short = harness(800.0);
    short.run();
    let settled = builds(&short);
    assert!(settled >= 3);
    let first = below(&short);
    for _ in 0..4 {
        short.step();
    }
    assert_eq!(builds(&short), settled, "built while out of sight");
    assert_eq!(below(&short), first, "the rows below kept their place");
}

#[test]
fn the_trail_checkbox_shows_and_hides_the_centreline_without_a_restart() {
    let mut h = harness(800.0);
    h.run();
    assert!(h.state().session.status().show_trail);
    let run = h.state().session.status().run_id;
    h.get_by_label("centreline trail").click();
    h.run();
    assert!(!h.state().session.status().show_trail);
    h.get_by_label("centreline trail").click();
    h.run();
    assert!(h.state().session.status().show_trail);
    assert_eq!(h.state().session.status().run_id, run, "no restart");
}
