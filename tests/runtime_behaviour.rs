//! Behaviour of the runtime: backpressure, drop policies, fan-out, failures, stop, and
//! scheduling-independent fan-in.

mod common;

mod runtime_ops;

use runtime_ops::*;

#[test]
fn block_policy_loses_nothing_and_bounds_the_queue() {
    let report = run_text(
        r#"
        [nodes.fast]
        operator = "util.tick"
        count = 3000
        rate = "max"
        [nodes.slow]
        operator = "test.record"
        key = "block"
        delay_us = 20
        inputs.in = { from = "fast.out", capacity = 8 }
        "#,
    );
    assert!(report.ok(), "{}", report.table());
    let e = report.edge("slow.in").unwrap();
    assert_eq!(e.sent, 3000);
    assert_eq!(e.delivered, 3000);
    assert_eq!(e.dropped + e.undelivered, 0);
    assert!(
        e.peak_depth <= 8,
        "queue depth {} exceeded capacity 8",
        e.peak_depth
    );
    assert_eq!(e.peak_depth, 8, "a fast producer should fill the queue");
    let s = seen("block");
    assert_eq!(s.items.len(), 3000);
    assert!(s.items.windows(2).all(|w| w[0].1 < w[1].1), "order kept");
    assert!(
        report.node("fast").unwrap().blocked_s > 0.0,
        "the producer waited"
    );
}

#[test]
fn drop_oldest_counts_exactly_what_it_drops() {
    let report = run_text(
        r#"
        [nodes.fast]
        operator = "util.tick"
        count = 2000
        rate = "max"
        [nodes.slow]
        operator = "test.record"
        key = "drop"
        delay_us = 50
        inputs.in = { from = "fast.out", capacity = 4, policy = "drop_oldest" }
        "#,
    );
    assert!(report.ok());
    let e = report.edge("slow.in").unwrap();
    let arrived = seen("drop").items.len() as u64;
    assert_eq!(e.sent, 2000);
    assert_eq!(e.delivered, arrived);
    assert_eq!(e.dropped, e.sent - arrived);
    assert!(e.dropped > 0, "a slow consumer under drop_oldest must drop");
    assert!(e.peak_depth <= 4);
    // The newest message always survives.
    assert_eq!(
        seen("drop").items.last().unwrap().1,
        Timestamp::from_secs_f64(199.9).0
    );
}

#[test]
fn latest_keeps_only_the_newest() {
    let report = run_text(
        r#"
        [nodes.fast]
        operator = "util.tick"
        count = 1000
        rate = "max"
        [nodes.slow]
        operator = "test.record"
        key = "latest"
        delay_us = 50
        inputs.in = { from = "fast.out", policy = "latest" }
        "#,
    );
    let e = report.edge("slow.in").unwrap();
    assert_eq!(e.capacity, 1);
    assert!(e.peak_depth <= 1);
    assert_eq!(e.dropped + e.delivered, 1000);
    assert_eq!(seen("latest").items.len() as u64, e.delivered);
}

#[test]
fn fan_out_delivers_the_same_arc_to_every_input() {
    let report = run_text(
        r#"
        [nodes.src]
        operator = "util.tick"
        count = 100
        rate = "max"
        [nodes.a]
        operator = "test.record"
        key = "fan-a"
        inputs.in = "src.out"
        [nodes.b]
        operator = "test.record"
        key = "fan-b"
        inputs.in = "src.out"
        [nodes.c]
        operator = "util.passthrough"
        inputs.in = "src.out"
        [nodes.d]
        operator = "test.record"
        key = "fan-c"
        inputs.in = "c.out"
        "#,
    );
    assert!(report.ok());
    let a: Vec<_> = seen("fan-a").items.iter().map(|i| (i.1, i.2)).collect();
    let b: Vec<_> = seen("fan-b").items.iter().map(|i| (i.1, i.2)).collect();
    let c: Vec<_> = seen("fan-c").items.iter().map(|i| (i.1, i.2)).collect();
    assert_eq!(a.len(), 100);
    assert_eq!(a, b, "both inputs see the same allocations");
    assert_eq!(a, c, "a passthrough forwards the same allocation");
}

fn failing_graph(panic: bool, key: &str) -> String {
    format!(
        r#"
        [nodes.src]
        operator = "util.tick"
        period_s = 0.001
        rate = 1.0
        [nodes.flaky]
        operator = "test.fail"
        at = 10
        panic = {panic}
        inputs.in = "src.out"
        [nodes.sink]
        operator = "test.record"
        key = "{key}"
        inputs.in = "flaky.out"
        [nodes.side]
        operator = "util.null"
        inputs.in = "src.out"
        "#
    )
}

#[test]
fn an_erroring_operator_stops_the_graph_and_is_named() {
    // The source is unbounded: only the failure can end this run.
    let report = run_text(&failing_graph(false, "fail-err"));
    assert_eq!(report.failures.len(), 1, "{}", report.table());
    let f = &report.failures[0];
    assert_eq!(f.node, "flaky");
    assert_eq!(f.operator, "test.fail");
    assert!(f.error.contains("sensor fault at message 10"));
    assert!(!f.panicked);
    let s = seen("fail-err");
    assert_eq!(s.items.len(), 10, "what the sink accepted before the fault");
    assert!(s.finished, "the sink was flushed");
    assert!(report.table().contains("node `flaky` (test.fail) failed"));
}

#[test]
fn a_panicking_operator_stops_the_graph_and_is_named() {
    let report = run_text(&failing_graph(true, "fail-panic"));
    assert_eq!(report.failures.len(), 1);
    let f = &report.failures[0];
    assert_eq!(f.node, "flaky");
    assert!(f.panicked);
    assert!(
        f.error.contains("sensor exploded at message 10"),
        "{}",
        f.error
    );
    assert!(seen("fail-panic").finished);
}

/// One source, two paths that meet again in a time-ordered merge, one path holding 50
/// messages back (5000 messages): at the default capacity (16) the merge waits for the held path while the
/// direct path's queue is full, and the source waits for the merge. That deadlocked; now the
/// full queue spills into its overflow while the merge waits, nothing is lost, the order is
/// still by time, and the metrics say how far it spilled.
#[test]
fn a_merge_of_two_paths_of_one_source_does_not_deadlock() {
    let sink = "operator = \"test.record\"\nkey = \"two-paths\"";
    let report = two_paths(5000, 50, sink, Duration::from_secs(60))
        .expect("the merge of two paths of one source deadlocked");
    assert!(report.ok(), "{}", report.table());
    let s = seen("two-paths");
    assert_eq!(s.items.len(), 10_000);
    assert!(
        s.items.windows(2).all(|w| w[0].1 <= w[1].1),
        "delivered in time order"
    );
    let direct = report.edge("sink.in").unwrap();
    assert_eq!(direct.sent, direct.delivered);
    let spilled: u64 = report.edges.iter().map(|e| e.spilled).sum();
    assert!(spilled > 0, "{}", report.table());
    // Bounded by the held-back path (50) and the queues, whatever the stream's length (5000):
    // the source cannot run further ahead of the batching node than its input queue allows,
    // and spilling ends as soon as the message the merge waits for arrives, not when the merge
    // is next scheduled (before that, a loaded machine measured over 300). 63 to 65 measured,
    // also with both cores busy.
    assert!(
        report.edges.iter().all(|e| e.peak_overflow <= 300),
        "{}",
        report.table()
    );
}

/// A path that holds back more messages than the spill can take (the overflow stops at
/// 100 000) still deadlocks; the watchdog sees the nodes wait on each other and ends the run
/// with a diagnostic naming the full edge, the merge and what it waits for, and the report
/// keeps what was counted.
#[test]
fn a_deadlock_the_spill_cannot_absorb_ends_the_run_with_a_diagnostic() {
    let sink = "operator = \"util.null\"";
    let report = two_paths(150_000, 120_000, sink, Duration::from_secs(120))
        .expect("the deadlock was not detected");
    assert!(!report.ok());
    let d = report
        .failures
        .iter()
        .find(|f| f.operator == "deadlock")
        .unwrap_or_else(|| panic!("no deadlock diagnostic:\n{}", report.table()));
    println!("{}", d.error);
    for part in [
        "`src` waits for room on `src.out -> sink.in` (16/16 queued and 100000 in its overflow",
        "`sink` holds a message, and its time-ordered merge waits for `sink.in` (from `held.out`)",
        "`held` waits for a message on any of `held.in` (from `src.out`)",
        "a larger `capacity` on `src.out -> sink.in`",
        "`merge = \"arrival\"` on `sink`",
    ] {
        assert!(d.error.contains(part), "missing {part:?} in\n{}", d.error);
    }
    // What was counted is reported: the spilled messages and those the held path took.
    let direct = report.edge("sink.in").unwrap();
    assert_eq!(direct.peak_overflow, 100_000, "{}", report.table());
    // The held path took more than the overflow holds, and (short of its 120 000) sent none.
    let held = report.edge("held.in").unwrap();
    assert!(held.sent > 100_000, "{}", report.table());
}

/// Runs `count` ticks into `sink` (its operator lines), directly and through a `test.batch`
/// of `held` messages, on a thread of its own; None if the run has not ended within `limit`.
fn two_paths(count: u64, held: u64, sink: &str, limit: Duration) -> Option<RunReport> {
    let text = format!(
        "[nodes.src]\noperator = \"util.tick\"\nrate = \"max\"\ncount = {count}\n\
         [nodes.held]\noperator = \"test.batch\"\nn = {held}\ninputs.in = \"src.out\"\n\
         [nodes.sink]\n{sink}\ninputs.in = [\"src.out\", \"held.out\"]\n"
    );
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(run_text(&text));
    });
    rx.recv_timeout(limit).ok()
}

/// A first stop (Ctrl-C) drains; a node that cannot drain keeps the run going until the
/// second (`abort`), which ends it at once: the report comes back with the nodes still running
/// reported as aborted and the messages counted so far.
#[test]
fn an_abort_ends_a_run_that_cannot_drain_and_still_reports() {
    let stop = rt::StopSignal::new();
    let s2 = stop.clone();
    std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        s2.stop();
        std::thread::sleep(Duration::from_millis(300));
        s2.abort();
    });
    let t0 = std::time::Instant::now();
    let report = run_with(
        r#"
        [nodes.src]
        operator = "util.tick"
        period_s = 0.01
        [nodes.sink]
        operator = "test.stuck"
        n = 1
        inputs.in = "src.out"
        "#,
        rt::RunOptions {
            progress: None,
            stop: Some(stop),
        },
    );
    assert!(
        t0.elapsed() < Duration::from_secs(60),
        "the abort did not end the run"
    );
    assert!(!report.ok());
    let f = report.failures.iter().find(|f| f.node == "sink").unwrap();
    assert!(f.error.contains("aborted"), "{}", f.error);
    let src = report.nodes.iter().find(|n| n.node == "src").unwrap();
    assert!(src.messages_out > 0, "{}", report.table());
}

/// A source that never waits, into a `drop_oldest` edge: the consumer still gets its share
/// (before the fix, 32 of 5 million arrived). A null sink is far faster than a tick source, so
/// a fair scheduler delivers most messages; a tenth is the bound, with room for a loaded
/// machine.
#[test]
fn a_dropping_producer_leaves_its_consumer_a_fair_share() {
    let n = 200_000u64;
    let report = run_text(&format!(
        r#"
        [nodes.src]
        operator = "util.tick"
        rate = "max"
        count = {n}
        [nodes.sink]
        operator = "util.null"
        inputs.in = {{ from = "src.out", policy = "drop_oldest" }}
        "#
    ));
    assert!(report.ok());
    let e = report.edge("sink.in").unwrap();
    assert_eq!(e.sent, n);
    assert_eq!(e.sent, e.delivered + e.dropped + e.undelivered);
    assert!(
        e.delivered * 10 >= n,
        "{} of {n} delivered under drop_oldest",
        e.delivered
    );
}

#[test]
fn run_command_exit_codes_and_metrics_json() {
    let bin = env!("CARGO_BIN_EXE_sonarflow");
    let out = std::process::Command::new(bin)
        .args(["run", "tests/graphs/invalid/unknown_operator.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "an invalid graph does not run");

    let dir = common::Scratch::new("metrics");
    let file = dir.join("m.json");
    let out = std::process::Command::new(bin)
        .args([
            "run",
            "graphs/example.toml",
            "--set",
            "timer.rate=\"max\"",
            "--quiet",
        ])
        .arg("--metrics-json")
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    let edges = m["edges"].as_array().unwrap();
    let thin = edges.iter().find(|e| e["to"] == "thin.in").unwrap();
    assert_eq!(thin["sent"], thin["delivered"]);
    let nodes = m["nodes"].as_array().unwrap();
    let timer = nodes.iter().find(|n| n["node"] == "timer").unwrap();
    assert_eq!(timer["messages_out"], 200);

    let out = std::process::Command::new(bin)
        .args([
            "run",
            "graphs/example.toml",
            "--set",
            "timer.rate=\"max\"",
            "--quiet",
        ])
        .args(["--metrics-json", "/nonexistent-dir/m.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write metrics"));
}

#[test]
fn stop_signal_ends_unbounded_sources_and_drains() {
    let stop = rt::StopSignal::new();
    let s2 = stop.clone();
    std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(200));
        s2.stop();
    });
    let report = run_with(
        r#"
        [nodes.src]
        operator = "util.tick"
        period_s = 0.01
        [nodes.sink]
        operator = "test.record"
        key = "stop"
        inputs.in = "src.out"
        "#,
        rt::RunOptions {
            progress: None,
            stop: Some(stop),
        },
    );
    assert!(report.ok());
    assert!(report.stopped);
    let s = seen("stop");
    assert!(s.finished);
    let e = report.edge("sink.in").unwrap();
    assert_eq!(
        e.sent,
        s.items.len() as u64,
        "everything sent before the stop arrived"
    );
    assert!(
        s.items.len() >= 2 && s.items.len() < 100,
        "{} ticks in ~0.2 s at 100 Hz",
        s.items.len()
    );
}

fn fan_in_order(key: &str) -> Vec<String> {
    let text = format!(
        r#"
        [nodes.a]
        operator = "test.jitter"
        name = "a"
        count = 200
        offset = 0
        step = 2
        max_delay_us = 300
        [nodes.b]
        operator = "test.jitter"
        name = "b"
        count = 200
        offset = 1
        step = 2
        max_delay_us = 300
        [nodes.merge]
        operator = "test.record"
        key = "{key}"
        inputs.in = [{{ from = "a.out", capacity = 2 }}, {{ from = "b.out", capacity = 2 }}]
        "#
    );
    let report = run_text(&text);
    assert!(report.ok());
    seen(key).items.iter().map(|i| i.3.clone()).collect()
}

#[test]
fn fan_in_order_does_not_depend_on_scheduling() {
    let first = fan_in_order("fanin-1");
    let second = fan_in_order("fanin-2");
    assert_eq!(first.len(), 400);
    assert_eq!(first, second);
    // Sensor-time order: a0 b0 a1 b1 ...
    let expected: Vec<String> = (0..200)
        .flat_map(|n| [format!("a{n}"), format!("b{n}")])
        .collect();
    assert_eq!(first, expected);
}

#[test]
fn replay_rate_paces_sources_by_sensor_time() {
    let t0 = std::time::Instant::now();
    let report = run_text(
        r#"
        [nodes.src]
        operator = "util.tick"
        period_s = 0.1
        count = 6
        rate = 2.0
        [nodes.sink]
        operator = "util.null"
        inputs.in = "src.out"
        "#,
    );
    // 0.5 s of sensor time at 2x takes at least 0.25 s of wall time.
    assert!(report.ok());
    assert!(t0.elapsed() >= Duration::from_millis(240));
    assert_eq!(report.edge("sink.in").unwrap().delivered, 6);
}

#[test]
fn a_merge_fed_by_a_sparse_and_a_busy_port_of_one_source_does_not_stall() {
    // The simulator sends its ground truth once and pings all the time; a node merging both
    // must not wait for the next truth message while the ping queue fills (watermarks).
    let report = run_text(
        r#"
        [nodes.sim]
        operator = "source.sim.sidescan"
        rate = "max"
        duration_s = 5
        objects = { count = 2 }
        [nodes.merge]
        operator = "test.record"
        key = "sparse"
        inputs.in = [{ from = "sim.truth", capacity = 1 }, { from = "sim.nav", capacity = 1 }, { from = "sim.pings", capacity = 1 }]
        "#,
    );
    assert!(report.ok());
    let s = seen("sparse");
    assert_eq!(s.items.len(), 1 + 2 * 61);
    assert!(
        s.items.windows(2).all(|w| w[0].1 <= w[1].1),
        "sensor-time order"
    );
}

#[test]
fn a_quiet_input_passes_on_its_producers_progress() {
    let report = run_text(
        r#"
        [nodes.src]
        operator = "test.sparse"
        count = 200
        [nodes.marks]
        operator = "test.marks"
        key = "marks"
        inputs.in = "src.quiet"
        [nodes.rest]
        operator = "util.null"
        inputs.in = "src.busy"
        "#,
    );
    assert!(report.ok());
    let items = seen("marks").items;
    assert_eq!(items[0].1, 0, "the one message comes first");
    assert_eq!(items[0].3, "message");
    let marks: Vec<i64> = items[1..].iter().map(|i| i.1).collect();
    assert!(items[1..].iter().all(|i| i.3 == "mark"));
    assert!(
        marks.len() >= 3,
        "watermarks while the busy output ran: {marks:?}"
    );
    assert!(
        marks.windows(2).all(|w| w[0] < w[1]),
        "strictly rising: {marks:?}"
    );
    assert!(marks.iter().all(|&t| t > 0 && t <= 2000), "{marks:?}");
}

/// A node that asks for `on_idle` gets it before every wait, the last one included: what it
/// holds never waits for a message that does not come. Messages queued behind the one it
/// is taking come in the same stretch.
#[test]
fn on_idle_comes_before_every_wait_and_before_the_end() {
    let report = run_text(
        r#"
        [nodes.fast]
        operator = "util.tick"
        count = 2000
        rate = "max"
        [nodes.gather]
        operator = "test.gather"
        key = "gather"
        inputs.in = { from = "fast.out", capacity = 8 }
        "#,
    );
    assert!(report.ok(), "{}", report.table());
    let s = seen("gather");
    assert!(s.finished, "something was still held at the end");
    assert_eq!(s.items.len(), 2000);
    assert!(s.items.windows(2).all(|w| w[0].1 < w[1].1), "order kept");
    // While it takes 50 µs a message the producer fills the queue: held several at a time.
    let most = s.items.iter().map(|i| i.0).max().unwrap_or(0);
    assert!(most > 1, "never more than one message between waits");
}

/// A time-ordered merge of a stream 11.6 days ahead (a clock jump) with a live, paced one
/// holds the stream ahead back until the live one catches up. That is not a deadlock (the
/// live input moves), and the run completes; but it does not wait without saying why: after
/// 5 s the watchdog names the waiting producer, the merge and the input it waits for.
#[test]
fn a_merge_held_back_by_a_clock_jump_says_why_it_waits() {
    let scratch = common::Scratch::new("jump");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args([
            "run",
            "tests/graphs/valid/clock_jump_merge.toml",
            "--metrics-json",
        ])
        .arg(scratch.join("metrics.json"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("`ahead` has waited 5 s for room on `ahead.out -> both.in`"),
        "{err}"
    );
    assert!(
        err.contains("waits for `both.in` (from `live.out`)"),
        "{err}"
    );
    assert!(!err.contains("deadlock"), "{err}");
}
