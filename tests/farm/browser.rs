//! The dashboard in a real browser (issue 18): headless Chromium driven by
//! WebDriver (Debian's `chromium` and `chromium-driver`, the `fantoccini`
//! client). It logs in, submits one job by pasting it and one by uploading
//! its file, watches the first one's generation count rise on a page that
//! is never reloaded, cancels the second from the jobs table, and checks
//! the workers page against the workers it started; it checks at 390 px
//! that no column is cut and no chart text is under 10 px, that a cancel
//! asks first, that the page says when the coordinator stops answering and
//! comes back, and that logging out ends the session. On the way it saves
//! screenshots at 1280x800 and at a phone's width (390 px) into
//! `$FTW_SCREENSHOTS` (default: `target/tmp/screenshots`); `.ci/run` keeps
//! them as artefacts and `FTW_SCREENSHOTS=docs` renews the ones in docs/.
//!
//! Without `chromedriver` on PATH the test fails and says what to install;
//! `FTW_SKIP_BROWSER_TEST=1` skips it on a machine without a browser.

use super::*;
use fantoccini::{Client, ClientBuilder, Locator};

const TOKEN: &str = "browser-token-0123";
const WIDE: (u32, u32) = (1280, 800);
const PHONE: (u32, u32) = (390, 844);

/// `chromedriver` on a free port of 127.0.0.1, killed when dropped.
fn start_chromedriver() -> Option<(Proc, u16)> {
    let found = Command::new("chromedriver")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !found {
        if std::env::var_os("FTW_SKIP_BROWSER_TEST").is_some() {
            eprintln!("FTW_SKIP_BROWSER_TEST is set and there is no chromedriver: skipped");
            return None;
        }
        panic!(
            "the dashboard's browser test needs chromedriver and chromium on PATH \
(Debian: apt-get install chromium chromium-driver); FTW_SKIP_BROWSER_TEST=1 skips it"
        );
    }
    let port = free_port();
    let child = Command::new("chromedriver")
        .arg(format!("--port={port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let driver = Proc {
        child,
        what: "chromedriver".into(),
    };
    let deadline = Instant::now() + Duration::from_secs(20);
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            Instant::now() < deadline,
            "chromedriver not listening in 20 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    Some((driver, port))
}

/// A headless Chromium session at the wide size.
async fn browser(driver_port: u16, profile: &Path) -> Client {
    let mut caps = serde_json::Map::new();
    caps.insert(
        "goog:chromeOptions".into(),
        serde_json::json!({
            "args": [
                "--headless=new",
                "--no-sandbox",
                "--disable-dev-shm-usage",
                "--disable-gpu",
                "--hide-scrollbars",
                format!("--window-size={},{}", WIDE.0, WIDE.1),
                format!("--user-data-dir={}", profile.display()),
            ]
        }),
    );
    ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
        .capabilities(caps)
        .connect(&format!("http://127.0.0.1:{driver_port}"))
        .await
        .expect("a WebDriver session with headless Chromium")
}

/// Sets the page's viewport (not the window) to `w` x `h` CSS pixels: the
/// window is sized by the difference its frame makes, measured again until
/// the viewport is right (a window left at a phone's width can report a
/// frame of the wrong size once).
async fn viewport(b: &Client, (w, h): (u32, u32)) {
    for _ in 0..3 {
        let sizes = b
            .execute(
                "return [window.outerWidth, window.innerWidth, window.outerHeight, window.innerHeight];",
                vec![],
            )
            .await
            .unwrap();
        let n = |i: usize| sizes[i].as_i64().unwrap_or(0);
        if (n(1), n(3)) == (i64::from(w), i64::from(h)) {
            return;
        }
        let dw = (n(0) - n(1)).max(0) as u32;
        let dh = (n(2) - n(3)).max(0) as u32;
        b.set_window_size(w + dw, h + dh).await.unwrap();
    }
}

fn screenshot_dir() -> PathBuf {
    let dir = std::env::var_os("FTW_SCREENSHOTS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_TARGET_TMPDIR")).join("screenshots"));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Saves the viewport as `dir/name.png` and checks its size.
async fn screenshot(b: &Client, name: &str, (w, h): (u32, u32)) {
    let png = b.screenshot().await.unwrap();
    // The PNG header: width and height, big-endian, at bytes 16..24.
    let size = (
        u32::from_be_bytes(png[16..20].try_into().unwrap()),
        u32::from_be_bytes(png[20..24].try_into().unwrap()),
    );
    assert_eq!(size, (w, h), "{name}: the screenshot's size");
    let path = screenshot_dir().join(format!("{name}.png"));
    std::fs::write(&path, png).unwrap();
    eprintln!("screenshot {}", path.display());
}

/// The text of the first element matching `css`. A live fragment may be
/// replaced between finding it and reading it; then it is found again
/// (at most 50 times).
async fn text(b: &Client, css: &str) -> String {
    let mut last = None;
    for _ in 0..50 {
        match b.find(Locator::Css(css)).await {
            Ok(e) => match e.text().await {
                Ok(t) => return t,
                Err(err) => last = Some(err),
            },
            Err(err) => last = Some(err),
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    panic!("no text of {css}: {last:?}");
}

/// The text in the submit form's job-file box.
async fn spec_text(b: &Client) -> Option<String> {
    b.find(Locator::Id("spec"))
        .await
        .unwrap()
        .prop("value")
        .await
        .unwrap()
}

/// Clicks the first element matching `css`.
async fn click(b: &Client, css: &str) {
    b.find(Locator::Css(css))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
}

/// The path of the page the browser shows.
async fn path(b: &Client) -> String {
    b.current_url().await.unwrap().path().to_string()
}

/// Waits (at most 10 s) until the browser shows the page at `expected`: a
/// click returns before the page it leads to has loaded.
async fn wait_path(b: &Client, expected: &str) {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let now = path(b).await;
        if now == expected {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "not at {expected} within 10 s but at {now}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The id of the job whose page the browser shows after a submit (it
/// waits at most 10 s for the page).
async fn landed_on_job(b: &Client) -> String {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(id) = path(b).await.strip_prefix("/jobs/") {
            return id.to_string();
        }
        assert!(
            Instant::now() < deadline,
            "the submit did not lead to the job's page: {} shows {}",
            b.current_url().await.unwrap(),
            text(b, "main").await
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// Waits (at most `secs`) until `pred` holds for the text of `css`; the
/// text it held.
async fn wait_text(b: &Client, css: &str, secs: u64, what: &str, pred: impl Fn(&str) -> bool) {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        if let Ok(e) = b.find(Locator::Css(css)).await {
            if let Ok(t) = e.text().await {
                if pred(&t) {
                    return;
                }
            }
        }
        assert!(Instant::now() < deadline, "not {what} within {secs} s");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// What is wrong with the page's layout at the browser's width: the page
/// wider than the screen, a cell hidden or cut off (outside a box that
/// scrolls), chart text under 10 CSS px. Empty when nothing is.
async fn layout_problems(b: &Client) -> Vec<String> {
    let found = b
        .execute(
            r#"const w=window.innerWidth;const out=[];
if(document.documentElement.scrollWidth>w+1)out.push('the page is '+document.documentElement.scrollWidth+' px wide on a '+w+' px screen');
const scrolls=el=>{const p=el.closest('.scroll');if(!p)return false;const cs=getComputedStyle(p);
 return (cs.overflowX==='auto'||cs.overflowX==='scroll')&&p.getBoundingClientRect().right<=w+1;};
document.querySelectorAll('main td, main th').forEach(c=>{const txt=c.textContent.trim();
 if(c.closest('table.rows thead'))return;
 if(getComputedStyle(c).display==='none'){if(txt!=='')out.push('hidden cell: '+txt);return;}
 const r=c.getBoundingClientRect();if(r.width===0&&txt!==''){out.push('cell of no width: '+txt);return;}
 if(r.right>w+1&&!scrolls(c))out.push('cell cut at '+Math.round(r.right)+' px: '+txt);});
document.querySelectorAll('div.chart svg text').forEach(t=>{const m=t.getScreenCTM();
 const px=parseFloat(getComputedStyle(t).fontSize)*Math.hypot(m.a,m.b);
 if(px<10)out.push('chart text of '+px.toFixed(1)+' px: '+t.textContent);});
if(document.querySelectorAll('div.chart svg text').length===0&&document.querySelector('div.chart'))out.push('a chart without text');
return out;"#,
            vec![],
        )
        .await
        .unwrap();
    found
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect()
}

/// The smallest text of the workspace plot on the page, in CSS px: its
/// smallest `font-size` in drawing units, scaled by its shown width over
/// its `viewBox` width.
async fn plot_text_px(b: &Client) -> f64 {
    let v = b
        .execute_async(
            r#"const done=arguments[arguments.length-1];const img=document.querySelector('img.plot');
fetch(img.src).then(r=>r.text()).then(t=>{const vb=t.match(/viewBox="([-\d. ]+)"/);
 const vw=parseFloat(vb[1].trim().split(/\s+/)[2]);
 const sizes=[...t.matchAll(/font-size="([\d.]+)"/g)].map(m=>parseFloat(m[1]));
 done(Math.min(...sizes)*img.getBoundingClientRect().width/vw);}).catch(e=>done(-1));"#,
            vec![],
        )
        .await
        .unwrap();
    v.as_f64().unwrap()
}

/// Checks the page at the browser's width: [`layout_problems`] finds none.
async fn assert_layout(b: &Client, what: &str) {
    let problems = layout_problems(b).await;
    assert!(problems.is_empty(), "{what}: {problems:#?}");
}

/// Whether the connection banner is shown.
async fn banner_shown(b: &Client) -> bool {
    let banner = b.find(Locator::Id("conn")).await.unwrap();
    banner.is_displayed().await.unwrap()
}

/// The job's record by gRPC, from a thread of its own (the browser's
/// runtime cannot block on another).
fn job_of(farm: &Farm, id: &str) -> JobStatus {
    std::thread::scope(|s| s.spawn(|| farm.job(id)).join().unwrap())
}

/// The job file the browser submits: the farm test's job with more
/// generations, so that it runs while the browser watches.
fn watched_job(name: &str, seed: u64) -> String {
    std::fs::read_to_string(job_file())
        .unwrap()
        .replace("name = \"farm-e2e\"", &format!("name = \"{name}\""))
        .replace("seed = 42", &format!("seed = {seed}"))
        .replace("max_generations = 12", "max_generations = 60")
}

#[test]
fn in_a_real_browser_the_dashboard_logs_in_submits_watches_cancels_and_counts_workers() {
    let _serial = serial();
    let Some((_driver, driver_port)) = start_chromedriver() else {
        return;
    };
    let mut farm = Farm::new(Some(TOKEN));
    let port = free_port();
    farm.start_coordinator_with(&["--http", &format!("127.0.0.1:{port}")]);
    farm.start_worker(1);
    farm.start_worker(1);
    let base = format!("http://127.0.0.1:{port}");
    let profile = farm.dir.path().join("chromium-profile");
    let upload = farm.dir.path().join("uploaded.toml");
    std::fs::write(&upload, watched_job("uploaded", 7)).unwrap();

    // A quick job that succeeds while the browser works: its page shows
    // the best design and its workspace plot.
    let done = farm.submit(&quick_job_file());

    rt().block_on(async {
        let b = browser(driver_port, &profile).await;
        viewport(&b, WIDE).await;

        // Log in: every page sends a visitor without the cookie there.
        b.goto(&format!("{base}/workers")).await.unwrap();
        assert_eq!(path(&b).await, "/login");
        let field = b.find(Locator::Css("input[name=token]")).await.unwrap();
        field.send_keys("wrong").await.unwrap();
        click(&b, "main form button").await;
        wait_text(&b, "main", 10, "the wrong token refused", |t| {
            t.contains("not the coordinator's client token")
        })
        .await;
        let field = b.find(Locator::Css("input[name=token]")).await.unwrap();
        field.send_keys(TOKEN).await.unwrap();
        click(&b, "main form button").await;
        wait_path(&b, "/").await;
        assert!(!b.current_url().await.unwrap().as_str().contains(TOKEN));
        // The cookie is HttpOnly: the page's scripts cannot read it.
        let cookie = b.execute("return document.cookie;", vec![]).await.unwrap();
        assert_eq!(cookie.as_str(), Some(""), "a script read the token cookie");

        // A refused job file is shown with its field, and its text kept.
        b.goto(&format!("{base}/submit")).await.unwrap();
        let bad = watched_job("refused", 1).replace("population = 24", "population = 0");
        let spec = b.find(Locator::Id("spec")).await.unwrap();
        spec.send_keys(&bad).await.unwrap();
        click(&b, "main form button").await;
        let error = text(&b, "pre.error").await;
        assert!(error.starts_with("error: ga.population"), "{error}");
        let kept = spec_text(&b).await;
        assert!(kept.unwrap_or_default().contains("population = 0"));
        screenshot(&b, "dashboard-submit-error", WIDE).await;

        // Paste a job file and submit it: the browser lands on its page.
        b.goto(&format!("{base}/submit")).await.unwrap();
        let spec = b.find(Locator::Id("spec")).await.unwrap();
        spec.send_keys(&watched_job("pasted", 42)).await.unwrap();
        click(&b, "main form button").await;
        let watched = landed_on_job(&b).await;
        assert_eq!(job_of(&farm, &watched).name, "pasted");

        // Its generation count rises while the page stays loaded: a mark
        // set on the page survives, so no reload happened.
        b.execute("window.ftwNoReload = true;", vec![])
            .await
            .unwrap();
        let generation = |t: &str| -> u64 {
            t.split_whitespace()
                .next()
                .and_then(|n| n.parse().ok())
                .unwrap_or(0)
        };
        let mut seen = Vec::new();
        let deadline = Instant::now() + Duration::from_secs(180);
        while seen.len() < 3 {
            let g = generation(&text(&b, "#generation").await);
            if seen.last() != Some(&g) && g > 0 {
                seen.push(g);
            }
            assert!(
                Instant::now() < deadline,
                "the page showed generations {seen:?} in 180 s"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let mark = b
            .execute("return window.ftwNoReload === true;", vec![])
            .await
            .unwrap();
        assert_eq!(mark.as_bool(), Some(true), "the page was reloaded");
        let stored = job_of(&farm, &watched).generations_done;
        assert!(
            seen.last().copied().unwrap() <= stored,
            "the page showed more generations ({seen:?}) than the job has ({stored})"
        );
        assert!(
            text(&b, "#live").await.contains("Convergence"),
            "no convergence chart"
        );
        screenshot(&b, "dashboard-job", WIDE).await;

        // Upload a job file instead of pasting it.
        b.goto(&format!("{base}/submit")).await.unwrap();
        let input = b.find(Locator::Id("file")).await.unwrap();
        input.send_keys(upload.to_str().unwrap()).await.unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            let v = spec_text(&b).await;
            if v.is_some_and(|v| v.contains("name = \"uploaded\"")) {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "the upload did not fill the form"
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        click(&b, "main form button[type=submit]").await;
        let cancelled = landed_on_job(&b).await;
        assert_eq!(job_of(&farm, &cancelled).name, "uploaded");

        // Cancel it from the jobs table: the link asks first; keeping it
        // running changes nothing, confirming cancels it.
        b.goto(&format!("{base}/")).await.unwrap();
        let link = format!("a.cancel[href=\"/jobs/{cancelled}/cancel\"]");
        click(&b, &link).await;
        wait_path(&b, &format!("/jobs/{cancelled}/cancel")).await;
        assert!(text(&b, "main").await.contains("cannot be resumed"));
        screenshot(&b, "dashboard-cancel-confirm", WIDE).await;
        click(&b, "#keep").await;
        wait_path(&b, &format!("/jobs/{cancelled}")).await;
        assert!(
            !job_of(&farm, &cancelled).is_final(),
            "keeping it running cancelled it"
        );
        b.goto(&format!("{base}/")).await.unwrap();
        click(&b, &link).await;
        wait_path(&b, &format!("/jobs/{cancelled}/cancel")).await;
        click(&b, "#confirm-cancel").await;
        wait_path(&b, &format!("/jobs/{cancelled}")).await;
        wait_text(&b, "#state", 10, "cancelled", |t| t == "cancelled").await;
        assert_eq!(job_of(&farm, &cancelled).state, Some(JobState::Cancelled));
        assert!(
            job_of(&farm, &watched).state == Some(JobState::Running),
            "the other job stopped too"
        );

        // The jobs table, refreshed by itself, shows both.
        b.goto(&format!("{base}/")).await.unwrap();
        wait_text(&b, "#jobs", 10, "both jobs listed", |t| {
            t.contains(&watched) && t.contains(&cancelled) && t.contains("cancelled")
        })
        .await;
        screenshot(&b, "dashboard-jobs", WIDE).await;

        // The workers page counts the two running workers.
        b.goto(&format!("{base}/workers")).await.unwrap();
        let rows = b.find_all(Locator::Css("main tbody tr")).await.unwrap();
        assert_eq!(rows.len(), 2, "worker rows");
        let names = text(&b, "main tbody").await;
        assert!(names.contains("w0") && names.contains("w1"), "{names}");
        assert!(
            names.contains("127.0.0.1:"),
            "the workers' addresses: {names}"
        );
        assert!(text(&b, "main").await.contains("2 workers connected."));
        screenshot(&b, "dashboard-workers", WIDE).await;

        // A succeeded job's page: the verified ratio, the best design's
        // DH table and its workspace plot.
        b.goto(&format!("{base}/jobs/{done}")).await.unwrap();
        wait_text(&b, "#state", 60, "succeeded", |t| t == "succeeded").await;
        b.refresh().await.unwrap();
        // Its figures say what they are: the ratio as a percent at its
        // fidelity, S_F and S_0max in units, why the search stopped.
        let ratio = text(&b, "#ratio").await;
        assert!(
            ratio.ends_with("% at grid 0.025") && ratio.contains('.'),
            "{ratio}"
        );
        let result: serde_json::Value = serde_json::from_slice(&farm.result_json(&done)).unwrap();
        assert_eq!(
            ratio,
            format!(
                "{:.4}% at grid 0.025",
                100.0 * result["ratio"].as_f64().unwrap()
            )
        );
        for (css, key) in [("#s-f", "s_f"), ("#s-0max", "s_0max")] {
            let shown = text(&b, css).await;
            assert!(shown.ends_with(" m^2"), "{css}: {shown}");
            let v: f64 = shown.split_whitespace().next().unwrap().parse().unwrap();
            let stored = result[key].as_f64().unwrap();
            assert!(
                (v - stored).abs() <= 1e-4 * stored.abs(),
                "{css}: {shown} vs {stored}"
            );
        }
        let stop = text(&b, "#stop").await;
        assert!(
            stop.starts_with("converged:") || stop.starts_with("generation cap:"),
            "{stop}"
        );
        assert!(text(&b, "#submitted").await.ends_with(" UTC"));
        assert!(text(&b, "details.defs")
            .await
            .contains("What these figures are"));
        // Result files are offered as downloads.
        let link = b
            .find(Locator::Css("ul.files a[download=\"result.json\"]"))
            .await
            .unwrap();
        let href = link.attr("href").await.unwrap().unwrap();
        assert_eq!(href, format!("/jobs/{done}/files/result.json?download"));
        let plot = b.find(Locator::Css("img.plot")).await.unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            let drawn = b
                .execute(
                    "return arguments[0].complete && arguments[0].naturalWidth > 0;",
                    vec![serde_json::to_value(&plot).unwrap()],
                )
                .await
                .unwrap();
            if drawn.as_bool() == Some(true) {
                break;
            }
            assert!(Instant::now() < deadline, "the workspace plot did not load");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        b.execute(
            "document.querySelector('#live table').scrollIntoView();",
            vec![],
        )
        .await
        .unwrap();
        screenshot(&b, "dashboard-job-done", WIDE).await;
        b.execute(
            "arguments[0].scrollIntoView();",
            vec![serde_json::to_value(&plot).unwrap()],
        )
        .await
        .unwrap();
        screenshot(&b, "dashboard-job-workspace", WIDE).await;
        let px = plot_text_px(&b).await;
        assert!(
            px >= 10.0,
            "the workspace plot's text is {px:.1} px at 1280 px"
        );
        assert_layout(&b, "a succeeded job's page at 1280 px").await;

        // An unknown job id is a page that says so.
        b.goto(&format!("{base}/jobs/job-999")).await.unwrap();
        assert!(text(&b, "main").await.contains("There is no job job-999"));

        // The active filter is shown.
        b.goto(&format!("{base}/?state=running")).await.unwrap();
        assert_eq!(text(&b, "nav.filter strong").await, "running");
        assert_eq!(text(&b, "h1").await, "Jobs: running");

        // At a phone's width every page reads: no column cut, no text of
        // the charts under 10 px, nothing wider than the screen but what
        // scrolls in its own box.
        viewport(&b, PHONE).await;
        b.goto(&format!("{base}/")).await.unwrap();
        wait_text(&b, "#jobs", 10, "the jobs listed", |t| t.contains(&watched)).await;
        assert!(text(&b, "#jobs").await.contains("pasted"), "the name shown");
        assert_layout(&b, "the jobs page at 390 px").await;
        screenshot(&b, "dashboard-jobs-phone", PHONE).await;
        b.goto(&format!("{base}/jobs/{watched}")).await.unwrap();
        wait_text(&b, "#live", 10, "the chart", |t| t.contains("Convergence")).await;
        assert_layout(&b, "a running job's page at 390 px").await;
        screenshot(&b, "dashboard-job-phone", PHONE).await;
        b.goto(&format!("{base}/jobs/{done}")).await.unwrap();
        assert_layout(&b, "a succeeded job's page at 390 px").await;
        let px = plot_text_px(&b).await;
        assert!(
            px >= 10.0,
            "the workspace plot's text is {px:.1} px at 390 px"
        );
        b.execute(
            "document.querySelector('table.dh').scrollIntoView();",
            vec![],
        )
        .await
        .unwrap();
        screenshot(&b, "dashboard-job-done-phone", PHONE).await;
        b.goto(&format!("{base}/workers")).await.unwrap();
        assert_layout(&b, "the workers page at 390 px").await;
        // The columns a phone lost before: each labelled and shown.
        for label in ["evaluations/s", "state"] {
            let css = format!("main tbody td[data-label=\"{label}\"]");
            let cell = b.find(Locator::Css(&css)).await.unwrap();
            assert!(cell.is_displayed().await.unwrap(), "{label} hidden");
        }
        assert_eq!(
            text(&b, "main tbody td[data-label=\"state\"]").await,
            "serving"
        );
        screenshot(&b, "dashboard-workers-phone", PHONE).await;

        // The coordinator stops: the running job's page says it lost the
        // connection and since when; restarted, it says the session is
        // gone (sessions live in the coordinator's memory) and after a new
        // login the page is current again.
        // A job that runs for as long as this takes (the watched one may
        // have ended).
        viewport(&b, WIDE).await;
        let long = farm.dir.path().join("long.toml");
        let spec = watched_job("kept-running", 9)
            .replace("max_generations = 60", "max_generations = 100000")
            .replace("stall_generations = 100", "stall_generations = 100000");
        std::fs::write(&long, spec).unwrap();
        let running = farm.submit(&long);
        b.goto(&format!("{base}/jobs/{running}")).await.unwrap();
        wait_text(&b, "#live", 60, "the chart", |t| t.contains("Convergence")).await;
        // Its whole time left (one figure: its stall is its cap).
        wait_text(&b, "#eta", 30, "an ETA", |t| {
            t.ends_with(" h") || t.contains(" h ")
        })
        .await;
        assert!(
            !banner_shown(&b).await,
            "a banner while the coordinator answers"
        );
        farm.kill_coordinator();
        wait_text(&b, "#conn", 30, "the lost-connection banner", |t| {
            t.starts_with("Lost the connection to the coordinator at")
        })
        .await;
        screenshot(&b, "dashboard-coordinator-down", WIDE).await;
        farm.start_coordinator_with(&["--http", &format!("127.0.0.1:{port}")]);
        wait_text(&b, "#conn", 30, "the log-in-again banner", |t| {
            t.contains("log in again")
        })
        .await;
        click(&b, "#conn a").await;
        wait_path(&b, "/login").await;
        let field = b.find(Locator::Css("input[name=token]")).await.unwrap();
        field.send_keys(TOKEN).await.unwrap();
        click(&b, "main form button").await;
        wait_path(&b, "/").await;
        b.goto(&format!("{base}/jobs/{running}")).await.unwrap();
        // The job was resumed from its stored generations.
        wait_text(&b, "#state", 30, "the resumed job running", |t| {
            t == "running"
        })
        .await;
        assert!(!banner_shown(&b).await, "the banner after logging in again");

        // Log out: the session ends and every page leads to the login form.
        click(&b, "header form.logout button").await;
        wait_path(&b, "/login").await;
        b.goto(&format!("{base}/workers")).await.unwrap();
        assert_eq!(path(&b).await, "/login", "a page after logging out");

        b.close().await.unwrap();
    });
}
