//! Watching agents and runs: a training job's live curve (through a kill
//! and a resume) and `mbrl plot`,
//! `mbrl render`'s clips (on headless EGL: Mesa's software renderer on a
//! machine without a GPU, `scripts/system-deps.sh render`), and the report
//! page, opened in headless Chromium (`scripts/system-deps.sh report`).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn mbrl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mbrl")).current_dir(env!("CARGO_MANIFEST_DIR")).args(args).output().unwrap()
}

fn ok(out: Output) -> String {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr)
}

/// fig2's MPO series, two seeds of 600 env steps (points at 0, 300, 600).
const SHORT_RUN: [&str; 15] = [
    "fig2", "--series", "mpo", "--seeds", "0-1", "--set", "env_steps=600", "--set", "eval_every=300", "--set", "checkpoint_every=600", "--set", "episode_length=100", "--set", "eval_episodes=1",
];

#[test]
fn a_training_job_writes_its_curve_as_it_goes_and_plot_draws_any_metric() {
    let dir = common::tempdir().unwrap();
    let res = dir.path().join("results");
    let res = res.to_str().unwrap();
    let log = ok(mbrl(&[&["--results", res, "run"], &SHORT_RUN[..]].concat()));
    // Without a terminal: a line per curve point, with env steps, returns and an ETA.
    assert!(log.contains("fig2: mpo / ant_gttp / β=0 / seed 1: 300/600 env steps, actor return") && log.contains("eta"), "{log}");
    let live: Vec<PathBuf> = std::fs::read_dir(Path::new(res).join("fig2/live")).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(live.len(), 2);
    for file in &live {
        let text = std::fs::read_to_string(file).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        for column in ["env_steps", "actor_return", "critic_loss", "kl_mean", "temperature", "env_steps_per_s", "learner_steps_per_s"] {
            assert!(header.contains(&column), "{column} missing: {header:?}");
        }
        let at = header.iter().position(|h| *h == "env_steps").unwrap();
        let steps: Vec<u64> = text.lines().skip(1).map(|l| l.split(',').nth(at).unwrap().parse().unwrap()).collect();
        assert_eq!(steps.len(), 3, "one row per evaluation point: {text}");
        assert!(steps.windows(2).all(|w| w[0] < w[1]) && steps[2] >= 600, "{steps:?}");
    }
    let figures = dir.path().join("figures");
    let md = ok(mbrl(&[&["--results", res, "plot"], &SHORT_RUN[..], &["--metric", "learner_steps", "--out", figures.to_str().unwrap()]].concat()));
    assert!(md.contains("| ant_gttp | mpo β=0 | 600 |") && md.contains("0: 3, 1: 3"), "{md}");
    // A plot under overrides is named by them, beside a plain one.
    let named = |p: &PathBuf| p.file_name().unwrap().to_string_lossy().starts_with("fig2_learner_steps@checkpoint_every=600,env_steps=600,") && p.extension().is_some_and(|x| x == "png");
    let png = std::fs::read_dir(&figures).unwrap().map(|e| e.unwrap().path()).find(named).expect("the plot, named by its set");
    let png = std::fs::metadata(png).unwrap();
    assert!(png.len() > 10_000, "a plot, not an empty canvas ({} bytes)", png.len());
    let out = mbrl(&[&["--results", res, "plot"], &SHORT_RUN[..], &["--metric", "nope", "--out", figures.to_str().unwrap()]].concat());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("no metric `nope`") && err.contains("policy_loss"), "{err}");
}

#[test]
fn a_resumed_run_holds_each_live_point_once() {
    use mbrl_amortize::catalogue::{Entry, Override, Selection};
    let dir = common::tempdir().unwrap();
    let sets: Vec<Override> = ["env_steps=700", "eval_every=100", "checkpoint_every=200", "episode_length=100", "eval_episodes=1"].iter().map(|s| s.parse().unwrap()).collect();
    let entry = Entry::load_with(&Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/fig2.yaml"), &["small".into()], &sets).unwrap();
    let selection = Selection { series: Some(vec!["mpo".into()]), seeds: Some(vec![0]), ..Selection::default() };
    let plan = entry.plan("small").unwrap().select(&selection).unwrap();
    let job = plan.jobs.training().unwrap()[0].clone();
    let store = mbrl_amortize::results::Store::new(dir.path(), "fig2");
    // Killed after 5 episodes: the last checkpoint (at 400 steps) holds the
    // points to 300; the live file had 400 too, which the resumed run measures again.
    let cut = mbrl_amortize::runner::train::train(&job, &store, Some(5)).unwrap();
    assert!(!cut.complete);
    let whole = mbrl_amortize::runner::train::train(&job, &store, None).unwrap();
    let live = std::fs::read_to_string(store.live_path(&job.id())).unwrap();
    let header: Vec<&str> = live.lines().next().unwrap().split(',').collect();
    let at = header.iter().position(|h| *h == "env_steps").unwrap();
    let steps: Vec<u64> = live.lines().skip(1).map(|l| l.split(',').nth(at).unwrap().parse().unwrap()).collect();
    let curve: Vec<u64> = whole.curve.iter().map(|p| p.env_steps).collect();
    assert_eq!(steps, curve, "the live file holds the stored curve's points, each once");
    assert_eq!(curve.len(), 8, "0, 100, ..., 700: {curve:?}");
}

/// Decodes a GIF's frames' count.
fn gif_frames(path: &Path) -> usize {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options.read_info(std::fs::File::open(path).unwrap()).unwrap();
    let mut n = 0;
    while decoder.read_next_frame().unwrap().is_some() {
        n += 1;
    }
    n
}

/// A GIF's first frame: width, height and RGBA pixels.
fn gif_first_frame(path: &Path) -> (usize, usize, Vec<u8>) {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options.read_info(std::fs::File::open(path).unwrap()).unwrap();
    let frame = decoder.read_next_frame().unwrap().unwrap();
    (frame.width as usize, frame.height as usize, frame.buffer.to_vec())
}

/// The mean absolute channel difference of two RGBA frames over the pixels `inside` picks by (x, y).
fn difference_where(a: &[u8], b: &[u8], width: usize, inside: impl Fn(usize, usize) -> bool) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (i, (p, q)) in a.chunks_exact(4).zip(b.chunks_exact(4)).enumerate() {
        if inside(i % width, i / width) {
            sum += p[..3].iter().zip(&q[..3]).map(|(x, y)| (*x as f64 - *y as f64).abs()).sum::<f64>() / 3.0;
            n += 1;
        }
    }
    sum / n.max(1) as f64
}

/// Pixels of the walking direction's magenta arrow (no model part has the colour).
fn arrow_pixels(rgba: &[u8]) -> usize {
    rgba.chunks_exact(4).filter(|p| p[0] > 170 && p[1] < 100 && p[2] > 120).count()
}

#[test]
fn a_clip_has_the_overlay_in_its_corner_and_the_walking_direction_on_the_floor() {
    let dir = common::tempdir().unwrap();
    let clip = |column: &str, overlay: bool| {
        let path = dir.path().join(format!("{column}_{overlay}.gif"));
        let mut args = vec!["render", "table1", "--row", "gaussian", "--column", column, "--seconds", "0.2", "--width", "400", "--height", "300", "--out", path.to_str().unwrap()];
        if !overlay {
            args.push("--no-overlay");
        }
        ok(mbrl(&args));
        gif_first_frame(&path)
    };
    let (w, h, with) = clip("ant_walk_forward", true);
    let (_, _, without) = clip("ant_walk_forward", false);
    assert_eq!((w, h), (400, 300));
    // The overlay's box (top left, three lines of text): changed, and holding white text.
    let in_box = |x: usize, y: usize| x < 120 && y < 60;
    let box_change = difference_where(&with, &without, w, in_box);
    let elsewhere = difference_where(&with, &without, w, |x, y| y > 120 || x > 250);
    assert!(box_change > 10.0 && elsewhere < 2.0, "the overlay changes its corner ({box_change:.1}) and nothing else ({elsewhere:.1})");
    let white = with.chunks_exact(4).enumerate().filter(|(i, p)| in_box(i % w, i / w) && p[..3].iter().all(|c| *c > 225)).count();
    let white_before = without.chunks_exact(4).enumerate().filter(|(i, p)| in_box(i % w, i / w) && p[..3].iter().all(|c| *c > 225)).count();
    assert!(white > 40 && white_before == 0, "white text in the corner: {white} pixels with the overlay, {white_before} without");
    // Walking draws its direction's arrow; go-to-target-pose has none (its target is the ghost).
    let walking = arrow_pixels(&without);
    let (_, _, gttp) = clip("ant_gttp", false);
    let gttp = arrow_pixels(&gttp);
    assert!(walking > 50 && gttp == 0, "arrow pixels: {walking} walking, {gttp} on GTTP");
}

#[test]
fn render_writes_a_two_second_clip_whose_frames_show_the_body_moving() {
    let dir = common::tempdir().unwrap();
    let clip = dir.path().join("ant.gif");
    let log = ok(mbrl(&["render", "table1", "--row", "gaussian", "--column", "ant_walk_forward", "--seconds", "2", "--out", clip.to_str().unwrap(), "--check"]));
    assert!(log.contains("51 frames at 25 fps, 100 control steps"), "{log}");
    assert_eq!(gif_frames(&clip), 51);
    // Beside the clip, its record: what it shows, and the return the log prints.
    let record: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("ant.json")).unwrap()).unwrap();
    assert_eq!((record["entry"].as_str(), record["budget"].as_str(), record["agent"].as_str(), record["column"].as_str()), (Some("table1"), Some("small"), Some("gaussian"), Some("ant_walk_forward")), "{record}");
    assert_eq!((record["steps"].as_u64(), record["episode"].as_u64(), record["task_label"].as_str()), (Some(100), Some(0), Some("Ant fwd")));
    let logged = log.split("return ").nth(1).and_then(|r| r.split(';').next()).unwrap();
    assert_eq!(format!("{:.1}", record["return"].as_f64().unwrap()), logged, "{log}");
    assert_eq!(record["clip"], "ant.gif");
    assert!(mbrl_amortize::results::ClipRecord::load_beside(&clip).unwrap().is_some());
    // Other bytes under the clip's name: the record no longer reads as its.
    let mut bytes = std::fs::read(&clip).unwrap();
    bytes.push(0);
    std::fs::write(&clip, &bytes).unwrap();
    let stale = mbrl_amortize::results::ClipRecord::load_beside(&clip).unwrap_err().to_string();
    assert!(stale.contains("ant.json") && stale.contains("not this clip"), "{stale}");
    // GTTP draws the target pose beside the body.
    let gttp = dir.path().join("gttp.gif");
    ok(mbrl(&["render", "table1", "--row", "gaussian", "--column", "ant_gttp", "--seconds", "0.4", "--out", gttp.to_str().unwrap(), "--check"]));
    // The OP3 (a light of its own in its scene) falls under the Gaussian, which ends its clip early.
    let op3 = dir.path().join("op3.gif");
    let log = ok(mbrl(&["render", "table1", "--row", "gaussian", "--column", "op3_walk_forward", "--seconds", "3", "--out", op3.to_str().unwrap(), "--check"]));
    let frames = gif_frames(&op3);
    assert!(frames > 2 && frames < 100, "3 s at 33 fps would be 100 frames; the fall ends it: {frames} ({log})");

    let out = mbrl(&["render", "table1", "--row", "nope", "--column", "ant_gttp", "--out", gttp.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("no row `nope`") && err.contains("gt_smc_pretrained"), "the valid rows: {err}");
    let out = mbrl(&["--results", dir.path().to_str().unwrap(), "render", "fig2", "--series", "mpo", "--column", "ant_gttp", "--out", gttp.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("no checkpoint"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = Command::new(env!("CARGO_BIN_EXE_mbrl"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("MBRL_EGL_LIBRARY", "/nonexistent/libEGL.so.1")
        .args(["render", "table1", "--row", "gaussian", "--column", "ant_gttp", "--out", gttp.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("libegl1 libegl-mesa0 libgl1-mesa-dri"), "names the packages: {err}");
}

/// The values of `attr` (`src`, `href`, `alt`) in a page's tags, other than anchors.
fn attrs(html: &str, attr: &str) -> Vec<String> {
    let key = format!(" {attr}=\"");
    html.split(&key).skip(1).map(|part| part[..part.find('"').unwrap()].to_string()).filter(|t| !t.starts_with('#')).collect()
}

/// Headless Chromium's arguments (Debian's package: `scripts/system-deps.sh report`).
fn chromium(profile: &Path) -> Command {
    let mut c = Command::new("chromium");
    c.args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars"]);
    c.arg(format!("--user-data-dir={}", profile.display()));
    c
}

/// A screenshot of `page`, checked to be neither blank nor black.
fn screenshot(page: &Path, dir: &Path) {
    let shot = dir.join("page.png");
    let out = chromium(&dir.join("chromium"))
        .args(["--window-size=1280,1600", &format!("--screenshot={}", shot.display()), &format!("file://{}", page.display())])
        .output()
        .expect("Debian's chromium (scripts/system-deps.sh report installs it)");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = &buf[..info.buffer_size()];
    let dark = px.chunks(info.color_type.samples()).filter(|p| p[..3].iter().all(|c| *c < 128)).count();
    let share = dark as f64 / (px.len() / info.color_type.samples()) as f64;
    assert!(share > 0.005 && share < 0.9, "the screenshot is blank or black: {share:.4} of its pixels dark");
}

/// Loads every image `srcs` names (relative to `dir`) in Chromium; the ones that failed to load.
fn images_failing_in_a_browser(dir: &Path, srcs: &[String]) -> Vec<String> {
    let list = serde_json::to_string(srcs).unwrap();
    let probe = dir.join("probe.html");
    std::fs::write(
        &probe,
        format!(
            "<html><body><script>const s={list};let ok=0,bad=[];const done=()=>{{if(ok+bad.length==s.length)document.body.setAttribute('data-result','loaded '+ok+' failed ['+bad.join(',')+']')}};\
             for(const src of s){{const i=new Image();i.onload=()=>{{ok++;done()}};i.onerror=()=>{{bad.push(src);done()}};i.src=src}}</script></body></html>"
        ),
    )
    .unwrap();
    let out = chromium(&dir.join("chromium-probe")).args(["--dump-dom", "--virtual-time-budget=10000", &format!("file://{}", probe.display())]).output().unwrap();
    std::fs::remove_file(&probe).unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    let result = dom.split("data-result=\"").nth(1).unwrap_or_else(|| panic!("the probe did not finish: {dom}"));
    let result = &result[..result.find('"').unwrap()];
    let loaded: usize = result.split(' ').nth(1).unwrap().parse().unwrap();
    let failed: Vec<String> = result[result.find('[').unwrap() + 1..result.len() - 1].split(',').filter(|f| !f.is_empty()).map(String::from).collect();
    assert_eq!(loaded + failed.len(), srcs.len(), "{result}");
    failed
}

/// The page's verdict counts (`data-kind` → count).
fn page_counts(html: &str) -> std::collections::BTreeMap<String, usize> {
    html.split("data-kind=\"")
        .skip(1)
        .map(|p| {
            let kind = p[..p.find('"').unwrap()].to_string();
            let n = p.split("<b>").nth(1).unwrap();
            (kind, n[..n.find('<').unwrap()].parse().unwrap())
        })
        .collect()
}

/// `check --json`'s verdict counts at `budget`, named as the page's badges are.
fn check_counts(res: &str, budget: &str) -> std::collections::BTreeMap<String, usize> {
    let out = mbrl(&["--results", res, "check", "--budget", budget, "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
    let mut counts = std::collections::BTreeMap::new();
    for c in json["claims"].as_array().unwrap() {
        let kind = match c["verdict"].as_str().unwrap() {
            "pass" => "pass",
            "fail" if !c["indicative"].is_null() => "indicative-fail",
            "fail" => "fail",
            "known_fail" => "known",
            "unsupported" => "unsupported",
            _ => "undecided",
        };
        *counts.entry(kind.to_string()).or_insert(0) += 1;
    }
    counts
}

#[test]
fn the_report_page_shows_tables_claims_figures_and_clips_in_a_browser() {
    let dir = common::tempdir().unwrap();
    let (d, res, figures) = (dir.path(), dir.path().join("results"), dir.path().join("figures"));
    let (res_s, fig_s) = (res.to_str().unwrap(), figures.to_str().unwrap());
    ok(mbrl(&["--results", res_s, "run", "table1", "--rows", "gaussian", "--columns", "ant_walk_forward", "--quiet"]));
    let clip = figures.join("clips/ant_walk_forward_gaussian_small.gif");
    ok(mbrl(&["--results", res_s, "render", "table1", "--row", "gaussian", "--column", "ant_walk_forward", "--seconds", "0.5", "--out", clip.to_str().unwrap()]));
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("figures/pretrain.png"), figures.join("pretrain.png")).unwrap();
    ok(mbrl(&["--results", res_s, "report", "--budget", "small", "--figures", fig_s]));
    let html = std::fs::read_to_string(res.join("index.html")).unwrap();
    assert!(html.contains("<h2>table1: MPC with fixed proposals</h2>") && html.contains("Claims of the paper") && html.contains("C1-ant"), "tables and claims");
    assert!(html.contains("(paper 615 ± 7)"), "the paper's numbers beside ours");
    assert!(html.contains("Run records") && html.contains("1 of 64 jobs"), "the records behind the budget");
    assert!(html.contains("src=\"report/table1_small.png\""), "Table 1's chart of ours against the paper's");
    assert!(html.contains("Agent <b>gaussian</b> on <b>Ant fwd</b> (table1), budget <code>small</code>: return <b>"), "the clip's caption: agent, task, budget, return");

    // One heading per section: the table's own title is not repeated under it.
    assert_eq!(html.matches("MPC with fixed proposals").count(), 1, "the entry's title once");
    // The best settings folded away, and nowhere else.
    assert_eq!(html.matches("Best settings").count(), html.matches("<details><summary>Best settings (").count());
    let folded = html.split("<details><summary>Best settings (").nth(1).expect("best settings in <details>");
    assert!(folded[..folded.find("</details>").unwrap()].contains("<th>Setting</th>"), "the settings table inside <details>");
    // A claim no run at this budget can decide is said so once, in its group.
    assert!(!html.contains("not runnable yet"), "no row reads `not runnable yet`");
    assert!(html.contains("not decidable at these budgets") && html.matches("C6-early-op3").count() == 1, "fig2's OP3 claim, once");

    // The summary's counts are the claims' verdicts.
    let (page, check) = (page_counts(&html), check_counts(res_s, "small"));
    for kind in ["pass", "fail", "indicative-fail", "known", "unsupported"] {
        assert_eq!(page.get(kind), check.get(kind), "{kind}: {page:?} against {check:?}");
    }
    let undecided: usize = ["pending", "never", "build"].iter().filter_map(|k| page.get(*k)).sum();
    assert_eq!(Some(&undecided), check.get("undecided"), "{page:?} against {check:?}");

    // Every link and image relative, inside results/, alt texts without paths.
    let (srcs, hrefs, alts) = (attrs(&html, "src"), attrs(&html, "href"), attrs(&html, "alt"));
    assert!(srcs.iter().any(|t| t.ends_with("clips/ant_walk_forward_gaussian_small.gif")) && srcs.iter().any(|t| t.ends_with("pretrain.png")), "{srcs:?}");
    for t in srcs.iter().chain(&hrefs) {
        assert!(!t.starts_with('/') && !t.contains(':') && !t.split('/').any(|c| c == ".."), "{t}: absolute or outside results/");
    }
    for alt in &alts {
        assert!(!alt.contains('/'), "an alt text with a path: {alt}");
    }
    // Copied alone, the folder keeps every image: on disk and in a browser.
    let copied = d.join("elsewhere/results");
    std::fs::create_dir_all(copied.parent().unwrap()).unwrap();
    assert!(Command::new("cp").arg("-r").arg(&res).arg(&copied).status().unwrap().success());
    std::fs::remove_dir_all(&figures).unwrap();
    for t in srcs.iter().chain(&hrefs) {
        assert!(copied.join(t).exists(), "the copied page links {t}, which does not exist");
    }
    assert_eq!(images_failing_in_a_browser(&copied, &srcs), Vec::<String>::new(), "images that do not load in the copy");
    screenshot(&copied.join("index.html"), d);
}
