//! The browser build (wasm32): the entry point, the bundled model and sample recording 00
//! compiled into the module (packed by `build.rs`, unpacked here on load), sample
//! recordings 01 and 02 fetched from `sample/` when opened, rounD files opened with the
//! browser's file picker or dropped on the page (read lazily: a recording's tracks file
//! only when it is opened), and exports as downloads. Everything else is the desktop app's
//! code.

use std::collections::BTreeMap;
use std::sync::mpsc::Sender;

use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use super::{AppArgs, Job, StudioApp};
use crate::dataset::round;
use crate::editing::studio::Scene;
use crate::files::packed::{self, Transform};
use crate::files::{Bytes, Files};

/// The model the browser build ships (the product default, `model::DEFAULT_MODEL`).
pub const BUNDLED_MODEL: &str = crate::model::DEFAULT_MODEL;

macro_rules! bundled {
    ($($dir:literal / $name:literal),* $(,)?) => {
        [$(
            (
                $name,
                Bytes::Static(include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/", $dir, "/", $name))),
            ),
        )*]
    };
}

/// A file `build.rs` packed into `OUT_DIR` for the module to carry.
macro_rules! packed_file {
    ($name:literal) => {
        (
            $name,
            include_bytes!(concat!(env!("OUT_DIR"), "/", $name)) as &'static [u8],
        )
    };
}

/// A file `build.rs` packed (zstd over `t`'s transform), restored to its original bytes.
fn unpack((name, z): (&str, &[u8]), t: Option<Transform>) -> Result<Bytes, String> {
    use std::io::Read;
    let mut body = Vec::new();
    ruzstd::decoding::StreamingDecoder::new(z)
        .map_err(|e| format!("bundled {name}: {e}"))?
        .read_to_end(&mut body)
        .map_err(|e| format!("bundled {name}: {e}"))?;
    match t {
        Some(t) => packed::unpack(t, &body)
            .map(Bytes::from)
            .map_err(|e| format!("bundled {name}: {e}")),
        None => Ok(body.into()),
    }
}

/// The sample recordings the page fetches from `sample/` when they are opened, rather
/// than carrying them: the module holds recording 00 only (the size goal counts what
/// the page loads before its first decode).
pub const FETCHED_RECORDINGS: [u32; 2] = [1, 2];

/// The three sample recordings of `assets/sample`: the meta files and recording 00 in
/// the module, the others' tracks and backgrounds waiting to be fetched.
pub(crate) fn bundled_sample() -> Result<WebData, String> {
    let mut read: BTreeMap<String, Bytes> = bundled![
        "assets/sample" / "00_recordingMeta.csv",
        "assets/sample" / "00_tracksMeta.csv",
        "assets/sample" / "00_background.png",
        "assets/sample" / "01_recordingMeta.csv",
        "assets/sample" / "01_tracksMeta.csv",
        "assets/sample" / "02_recordingMeta.csv",
        "assets/sample" / "02_tracksMeta.csv",
    ]
    .into_iter()
    .map(|(n, b)| (n.to_string(), b))
    .collect();
    read.insert(
        "00_tracks.csv".into(),
        unpack(packed_file!("00_tracks.csv.zst"), Some(Transform::Columns))?,
    );
    let lazy = FETCHED_RECORDINGS
        .iter()
        .flat_map(|&id| [round::tracks_file_name(id), round::background_file_name(id)])
        .map(|n| (n.clone(), WebFile::Fetched(format!("sample/{n}"))))
        .collect();
    Ok(WebData {
        label: "bundled sample".into(),
        read,
        lazy,
    })
}

/// The bundled model folder (`models/pita-smooth`: card, weights, latent space, attribute
/// directions) under `pita-smooth/`; the weights and latent space as `build.rs` packed them.
pub fn bundled_models() -> Result<Files, String> {
    let mut files: BTreeMap<String, Bytes> = bundled![
        "models/pita-smooth" / "card.json",
        "models/pita-smooth" / "attributes.json",
    ]
    .into_iter()
    .map(|(n, b)| (n.to_string(), b))
    .collect();
    files.insert(
        "model.safetensors".into(),
        unpack(
            packed_file!("model.safetensors.zst"),
            Some(Transform::Planes),
        )?,
    );
    files.insert(
        "latent.json".into(),
        unpack(packed_file!("latent.json.zst"), None)?,
    );
    Ok(Files::memory(
        "bundled models",
        files
            .into_iter()
            .map(|(n, b)| (format!("{BUNDLED_MODEL}/{n}"), b)),
    ))
}

/// The session the app saved in this browser (eframe keeps it in local storage), read
/// before the app starts to know which recording it will open.
fn saved_session() -> Option<crate::editing::studio::Session> {
    struct Saved;
    impl eframe::Storage for Saved {
        fn get_string(&self, key: &str) -> Option<String> {
            eframe::web::storage::local_storage_get(key)
        }
        fn set_string(&mut self, _: &str, _: String) {}
        fn remove_string(&mut self, _: &str) {}
        fn flush(&mut self) {}
    }
    eframe::get_value(&Saved, super::SESSION_KEY)
}

thread_local! {
    static STARTED: web_time::Instant = web_time::Instant::now();
}

/// Starts the app on the page's `<canvas id="pita_canvas">`.
pub fn start() {
    STARTED.with(|_| ());
    let _ = eframe::WebLogger::init(log::LevelFilter::Info);
    wasm_bindgen_futures::spawn_local(async {
        let Some(document) = web_sys::window().and_then(|w| w.document()) else {
            log::error!("PITA Studio: no document");
            return;
        };
        let Some(canvas) = document
            .get_element_by_id("pita_canvas")
            .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
        else {
            log::error!("PITA Studio: the page has no <canvas id=\"pita_canvas\">");
            return;
        };
        let loading = document.get_element_by_id("loading");
        let fail = |e: String| {
            if let Some(l) = &loading {
                l.set_inner_html("PITA Studio could not start: the browser console says why.");
            }
            log::error!("PITA Studio: starting the app: {e}");
        };
        let (mut sample, models) = match (bundled_sample(), bundled_models()) {
            (Ok(s), Ok(m)) => (s, m),
            (Err(e), _) | (_, Err(e)) => return fail(e),
        };
        // The recording the app opens first (the address's, or the saved session's) is
        // fetched now if it waits: the app opens it as it starts.
        let select = selection_from_query();
        let first = match select {
            Some((rec, _)) => Some(rec),
            None => saved_session().and_then(|s| s.recording),
        };
        if let Some(rec) = first {
            if let Err(e) = sample.fetch(rec).await {
                return fail(e);
            }
        }
        let args = AppArgs {
            data: sample.files(),
            models,
            catalog: Default::default(),
            default_model: BUNDLED_MODEL.into(),
            restore: true,
            select,
        };
        let started = eframe::WebRunner::new()
            .start(
                canvas,
                eframe::WebOptions::default(),
                Box::new(|cc| {
                    let mut app = StudioApp::new(cc, args);
                    app.web_data = Some(sample);
                    Ok(Box::new(app))
                }),
            )
            .await;
        match started {
            Ok(()) => {
                if let Some(l) = &loading {
                    l.remove();
                }
            }
            Err(e) => fail(format!("{e:?}")),
        }
    });
}

/// The value of `key` in the page address's query (`?key=value&…`).
fn query(key: &str) -> Option<String> {
    let search = web_sys::window()?.location().search().ok()?;
    search
        .trim_start_matches('?')
        .split('&')
        .filter_map(|kv| kv.split_once('='))
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v.to_string())
}

/// `?recording=R&track=T` in the page's address selects a vehicle at start.
fn selection_from_query() -> Option<(u32, Option<u32>)> {
    let rec = query("recording")?.parse().ok()?;
    Some((rec, query("track").and_then(|t| t.parse().ok())))
}

/// A file the user handed to the page, read only when needed.
#[derive(Clone)]
pub(crate) enum WebFile {
    Picked(web_sys::File),
    Dropped(egui::DroppedFileHandle),
    /// At this address, relative to the page (the sample's recordings 01 and 02).
    Fetched(String),
}

impl WebFile {
    async fn bytes(&self) -> Result<Vec<u8>, String> {
        match self {
            WebFile::Picked(f) => {
                let buf = wasm_bindgen_futures::JsFuture::from(f.array_buffer())
                    .await
                    .map_err(|e| format!("{}: {e:?}", f.name()))?;
                Ok(js_sys::Uint8Array::new(&buf).to_vec())
            }
            WebFile::Dropped(h) => h.bytes_async().await,
            WebFile::Fetched(url) => {
                let js = |e: JsValue| format!("fetching {url}: {e:?}");
                let window = web_sys::window().ok_or("no window")?;
                let resp: web_sys::Response =
                    wasm_bindgen_futures::JsFuture::from(window.fetch_with_str(url))
                        .await
                        .map_err(js)?
                        .dyn_into()
                        .map_err(js)?;
                if !resp.ok() {
                    return Err(format!("fetching {url}: HTTP {}", resp.status()));
                }
                let buf = wasm_bindgen_futures::JsFuture::from(resp.array_buffer().map_err(js)?)
                    .await
                    .map_err(js)?;
                Ok(js_sys::Uint8Array::new(&buf).to_vec())
            }
        }
    }
}

/// rounD files handed to the page: the meta files read, the large ones waiting.
pub(crate) struct WebData {
    pub label: String,
    pub read: BTreeMap<String, Bytes>,
    pub lazy: BTreeMap<String, WebFile>,
}

impl WebData {
    /// The meta files as a rounD folder (enough to list the recordings).
    pub fn files(&self) -> Files {
        Files::memory(self.label.clone(), self.read.clone())
    }

    /// Reads recording `id`'s waiting files now (they join the files read).
    async fn fetch(&mut self, id: u32) -> Result<(), String> {
        for name in [round::tracks_file_name(id), round::background_file_name(id)] {
            if let Some(f) = self.lazy.remove(&name) {
                let b = f
                    .bytes()
                    .await
                    .map_err(|e| format!("reading {name}: {e}"))?;
                self.read.insert(name, b.into());
            }
        }
        Ok(())
    }
}

/// Whether `name` is one of the four rounD file kinds, and whether it is read at once.
fn round_kind(name: &str) -> Option<bool> {
    round::parse_file_name(name).map(|(_, kind)| kind.is_meta())
}

/// Reads the meta files of `files` and sends the data to the app.
async fn receive(
    label: String,
    files: Vec<(String, WebFile)>,
    tx: Sender<Job>,
    ctx: egui::Context,
) {
    let mut data = WebData {
        label,
        read: BTreeMap::new(),
        lazy: BTreeMap::new(),
    };
    for (name, f) in files {
        match round_kind(&name) {
            Some(true) => match f.bytes().await {
                Ok(b) => {
                    data.read.insert(name, b.into());
                }
                Err(e) => {
                    let _ = tx.send(Job::Failed(format!("reading {name}: {e}")));
                    ctx.request_repaint();
                    return;
                }
            },
            Some(false) => {
                data.lazy.insert(name, f);
            }
            None => {}
        }
    }
    let _ = tx.send(if data.read.is_empty() {
        Job::Failed(
            "no rounD files among them (NN_recordingMeta.csv, NN_tracksMeta.csv, NN_tracks.csv)"
                .into(),
        )
    } else {
        Job::WebData(data)
    });
    ctx.request_repaint();
}

/// Opens the browser's file picker (a folder picker with `folder`); what the user picks
/// arrives as a [`Job::WebData`].
pub(crate) fn pick(folder: bool, tx: Sender<Job>, ctx: egui::Context) -> Result<(), String> {
    let document = web_sys::window()
        .and_then(|w| w.document())
        .ok_or("no document")?;
    let input = document
        .create_element("input")
        .and_then(|e| {
            e.dyn_into::<web_sys::HtmlInputElement>()
                .map_err(Into::into)
        })
        .map_err(|e| format!("{e:?}"))?;
    input.set_type("file");
    input.set_multiple(true);
    if folder {
        input.set_webkitdirectory(true);
    } else {
        input.set_accept(".csv,.png");
    }
    let el = input.clone();
    let on_change = Closure::once_into_js(move || {
        let Some(list) = el.files() else { return };
        let files: Vec<(String, WebFile)> = (0..list.length())
            .filter_map(|i| list.get(i))
            .map(|f| (f.name(), WebFile::Picked(f)))
            .collect();
        let label = if folder {
            "picked folder"
        } else {
            "picked files"
        };
        wasm_bindgen_futures::spawn_local(receive(label.into(), files, tx, ctx));
    });
    input.set_onchange(Some(on_change.unchecked_ref()));
    input.click();
    Ok(())
}

/// Files dropped on the page.
pub(crate) fn receive_dropped(
    dropped: Vec<egui::DroppedFileHandle>,
    tx: Sender<Job>,
    ctx: egui::Context,
) {
    let files = dropped
        .into_iter()
        .map(|h| {
            let name = h
                .path()
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            (name, WebFile::Dropped(h))
        })
        .collect();
    wasm_bindgen_futures::spawn_local(receive("dropped files".into(), files, tx, ctx));
}

/// Reads recording `id`'s waiting files, loads it, and sends the scene to the app.
pub(crate) fn load_recording(
    app: &StudioApp,
    id: u32,
    tx: Sender<Job>,
    ctx: egui::Context,
) -> bool {
    let Some(data) = app.web_data.as_ref() else {
        return false;
    };
    let names = [round::tracks_file_name(id), round::background_file_name(id)];
    let waiting: Vec<(String, WebFile)> = names
        .iter()
        .filter_map(|n| Some((n.clone(), data.lazy.get(n)?.clone())))
        .collect();
    if waiting.is_empty() {
        return false;
    }
    let (label, read, catalog) = (
        data.label.clone(),
        data.read.clone(),
        app.studio
            .as_ref()
            .map(|s| s.catalog.clone())
            .unwrap_or_default(),
    );
    wasm_bindgen_futures::spawn_local(async move {
        let mut files = read;
        for (name, f) in waiting {
            match f.bytes().await {
                Ok(b) => {
                    files.insert(name, b.into());
                }
                Err(e) => {
                    let _ = tx.send(Job::Failed(format!("reading {name}: {e}")));
                    ctx.request_repaint();
                    return;
                }
            }
        }
        let scene = Scene::load(&Files::memory(label, files), id, &catalog);
        let _ = tx.send(Job::Scene(Box::new(scene)));
        ctx.request_repaint();
    });
    true
}

/// Offers `files` (name, bytes) as downloads; a `/` in a name becomes `_` (browsers save
/// into one folder). Returns the names.
pub(crate) fn download_all(files: &[(String, Vec<u8>)]) -> Result<Vec<String>, String> {
    let window = web_sys::window().ok_or("no window")?;
    let document = window.document().ok_or("no document")?;
    let mut names = Vec::new();
    for (name, bytes) in files {
        let name = name.replace('/', "_");
        let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes.as_slice()));
        let js = |e: JsValue| format!("{name}: {e:?}");
        let blob = web_sys::Blob::new_with_u8_array_sequence(&parts).map_err(js)?;
        let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(js)?;
        let a = document
            .create_element("a")
            .map_err(js)?
            .dyn_into::<web_sys::HtmlAnchorElement>()
            .map_err(|e| js(e.into()))?;
        a.set_href(&url);
        a.set_download(&name);
        a.click();
        // The download has started from the URL by the next task; free it then.
        let revoke = Closure::once_into_js(move || {
            let _ = web_sys::Url::revoke_object_url(&url);
        });
        let _ = window
            .set_timeout_with_callback_and_timeout_and_arguments_0(revoke.unchecked_ref(), 1000);
        names.push(name);
    }
    Ok(names)
}

/// Logs, once, that the app shows a recording (and the selected vehicle's variant): the
/// browser test waits for this line.
pub(crate) fn log_ready(app: &mut StudioApp) {
    if app.ready_logged {
        return;
    }
    let Some(st) = app.studio.as_ref() else {
        return;
    };
    let Some(scene) = st.scene.as_ref() else {
        return;
    };
    if st.track.is_some() && st.model().is_some() && st.generated.is_none() {
        return;
    }
    app.ready_logged = true;
    let variant = match (&st.generated, st.track) {
        (Some(g), Some(t)) => format!(
            ", track {t} decoded in {:.1} ms, projected in {:.1} ms and checked in {:.1} ms",
            g.decode_ms, g.project_ms, g.check_ms
        ),
        _ => String::new(),
    };
    log::info!(
        "PITA Studio ready: {}, recording {:02} ({} tracks), model {}{variant}; {:.2} s after start",
        st.data.label(),
        scene.recording.meta.recording_id,
        scene.recording.tracks.len(),
        st.model().map_or("none", |(n, _)| n),
        STARTED.with(|t| t.elapsed().as_secs_f64()),
    );
    if let Some(n) = query("bench").and_then(|n| n.parse::<usize>().ok()) {
        bench_edits(app, n);
    }
    if let Some(rounds) = query("bench-intent").and_then(|n| n.parse::<usize>().ok()) {
        bench_intent(app, rounds);
    }
}

/// `?bench-intent=R`: R rounds of `benches/intent.rs`'s attribute and path drags
/// ([`crate::editing::latency`]), timed in this browser.
fn bench_intent(app: &mut StudioApp, rounds: usize) {
    let Some(st) = app.studio.as_mut() else {
        return;
    };
    match crate::editing::latency::intent_latency(st, rounds) {
        Ok(latency) => {
            for line in latency.summary() {
                log::info!("bench: intent, {line}");
            }
        }
        Err(e) => log::error!("bench: intent edits failed: {e}"),
    }
    log::info!("bench: intent done");
}

/// `?bench=N`: N slider edits of the selected vehicle, timed in this browser; logs the
/// median decode and check times (the figures in docs/benchmarks.md).
fn bench_edits(app: &mut StudioApp, n: usize) {
    let Some(st) = app.studio.as_mut() else {
        return;
    };
    let Some(base) = st.edit.as_ref().map(|e| e.sliders.values.clone()) else {
        log::error!("bench: no vehicle selected (add &recording=R&track=T)");
        return;
    };
    let quantile = |v: &mut Vec<f64>, q: f64| {
        v.sort_by(f64::total_cmp);
        v.get(((v.len() as f64 - 1.0) * q).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    // Converged edits (a click or a typed value), then the frames of a drag (the
    // projection on the drag budget).
    for (label, dragging) in [("converged", false), ("drag budget", true)] {
        st.dragging = dragging;
        let (mut decode, mut project, mut check, mut total) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut refused = 0;
        // (total, edit, decode, projection, check, iterations) of each edit, for the
        // slowest ones' line.
        let mut edits: Vec<(f64, usize, f64, f64, f64, usize)> = Vec::new();
        for i in 0..n {
            let k = i % base.len();
            // An edit whose decode cannot be projected is refused (the app shows why).
            if st
                .set_slider(k, base[k] + 0.5 * (1 + i % 3) as f64, dragging)
                .is_err()
            {
                refused += 1;
                continue;
            }
            if let Some(g) = &st.generated {
                decode.push(g.decode_ms);
                project.push(g.project_ms);
                check.push(g.check_ms);
                total.push(g.decode_ms + g.project_ms + g.check_ms);
                let iterations = g.ego.projection.as_ref().map_or(0, |r| r.iterations);
                edits.push((
                    g.decode_ms + g.project_ms + g.check_ms,
                    i,
                    g.decode_ms,
                    g.project_ms,
                    g.check_ms,
                    iterations,
                ));
            }
        }
        log::info!(
            "bench: {n} slider edits, {label}: median decode {:.2} ms, median projection {:.2} \
             ms, median check {:.2} ms; edit total median {:.2} ms, p99 {:.2} ms; {refused} \
             refused (projection did not converge)",
            quantile(&mut decode, 0.5),
            quantile(&mut project, 0.5),
            quantile(&mut check, 0.5),
            quantile(&mut total, 0.5),
            quantile(&mut total, 0.99)
        );
        edits.sort_by(|a, b| b.0.total_cmp(&a.0));
        let slowest: Vec<String> = edits
            .iter()
            .take(4)
            .map(|e| {
                format!(
                    "edit {} {:.1} ms (decode {:.1}, projection {:.1} in {} iterations, check {:.1})",
                    e.1, e.0, e.2, e.3, e.5, e.4
                )
            })
            .collect();
        log::info!("bench: {label}, slowest: {}", slowest.join("; "));
    }
    st.dragging = false;
    let _ = st.reset();
}
