//! `embroider serve`: a local page to see a design, steer it with the paper's slider (§3.4,
//! Figure 7) and edit its strokes and outlines, over a [`LiveDesign`].
//!
//! [`Server::open`] reads the design and binds `127.0.0.1:PORT` (port 0 picks a free one);
//! [`Server::run`] answers until the process ends, [`Server::spawn`] in a background thread
//! until the returned handle is dropped (what the tests use). `docs/serve.md` lists the API.
//!
//! Safety rules, each enforced here rather than left to the page:
//! - only the loopback address, and only requests whose `Host` header is exactly the
//!   `127.0.0.1:PORT` printed (a DNS-rebinding page on another name gets 403);
//! - no request from another site's page (an `Origin` other than the page's, or
//!   `Sec-Fetch-Site` cross-site or same-site: 403), so no page on the web can edit or save
//!   the design through the user's browser;
//! - bodies of at most [`ServeOptions::body_limit`] bytes (413);
//! - no path from a request reaches the file system: the routes are fixed, the assets are
//!   embedded in the binary, the image is the bytes [`LiveDesign`] read at open;
//! - the only files written are the design and its `.bak` (through a temporary file in the
//!   same folder, renamed over the design).
//!
//! ```no_run
//! use embroider_cli::serve::{ServeOptions, Server};
//!
//! let server = Server::open(ServeOptions::new("design.json"))?;
//! println!("{}", server.url());
//! server.run()?;
//! # Ok::<(), embroider_cli::Error>(())
//! ```

mod api;
mod save;

use std::net::{Ipv4Addr, SocketAddr, TcpListener};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};

use axum::Router;
use axum::body::Body;
use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use embroider_fields::LabelmeDocument;

use crate::{Error, LiveDesign, PipelineParams, Rerun};

/// The default [`ServeOptions::body_limit`]: 1 MiB, far above any edit (a new region of a
/// thousand vertices is about 40 kB) and far below what could tie the server up.
pub const BODY_LIMIT_BYTES: usize = 1 << 20;

/// The sewing speed the page's time estimate assumes, in stitches per minute: a common
/// speed for single-needle home machines (industrial heads run 800 to 1200).
pub const STITCHES_PER_MINUTE: f64 = 600.0;

/// What [`Server::open`] serves.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct ServeOptions {
    /// The Labelme JSON file; Save writes it back (and `<file>.bak`).
    pub design: PathBuf,
    /// The port on 127.0.0.1; 0 picks a free one. Default: 0.
    pub port: u16,
    /// The options the design opens with. Default: [`PipelineParams::default`].
    pub params: PipelineParams,
    /// Largest request body accepted, bytes. Default: [`BODY_LIMIT_BYTES`].
    pub body_limit: usize,
}

impl ServeOptions {
    /// Serve `design` on a free port with the default options.
    pub fn new(design: impl Into<PathBuf>) -> ServeOptions {
        ServeOptions {
            design: design.into(),
            port: 0,
            params: PipelineParams::default(),
            body_limit: BODY_LIMIT_BYTES,
        }
    }
}

embroider_core::setters!(non_const ServeOptions {
    with_port => port: u16,
    with_params => params: PipelineParams,
    with_body_limit => body_limit: usize,
});

/// The design and what the page last saw of it, behind the server's mutex.
struct Session {
    live: LiveDesign,
    /// What the last change re-ran (`None` before the first).
    last: Option<Rerun>,
    /// Edits since the file was read or saved.
    dirty: bool,
}

/// What every request handler shares.
struct Shared {
    /// `127.0.0.1:PORT`, the only `Host` accepted.
    host: String,
    /// The design file.
    file: PathBuf,
    body_limit: usize,
    session: Mutex<Session>,
}

impl Shared {
    /// Runs `f` on the session in a blocking thread: the pipeline takes from milliseconds to
    /// seconds and must not hold up the sockets. One change at a time (the mutex).
    async fn with<T: Send + 'static>(
        self: &Arc<Shared>,
        f: impl FnOnce(&Shared, &mut Session) -> Result<T, api::ApiError> + Send + 'static,
    ) -> Result<T, api::ApiError> {
        let shared = Arc::clone(self);
        tokio::task::spawn_blocking(move || {
            // A panic cannot leave the design half changed (LiveDesign changes all or
            // nothing), so a poisoned lock is still a consistent design.
            let mut session = shared
                .session
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            f(&shared, &mut session)
        })
        .await
        .unwrap_or_else(|_| Err(api::ApiError::internal("the design worker panicked")))
    }
}

/// A design opened and a socket bound, not yet answering (see the module docs).
pub struct Server {
    listener: TcpListener,
    addr: SocketAddr,
    shared: Arc<Shared>,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server")
            .field("addr", &self.addr)
            .field("design", &self.shared.file)
            .finish_non_exhaustive()
    }
}

impl Server {
    /// Reads the design, runs the pipeline once and binds the socket. Errors are the CLI's:
    /// the document's, the pipeline's, or [`Error::Listen`].
    pub fn open(options: ServeOptions) -> Result<Server, Error> {
        options.params.validate().map_err(|e| Error::Params {
            source_name: options.design.display().to_string(),
            source: Box::new(e),
        })?;
        let doc = LabelmeDocument::from_path(&options.design)?;
        let live = LiveDesign::new(doc, options.params)?;
        let want = SocketAddr::from((Ipv4Addr::LOCALHOST, options.port));
        let listen_error = |source| Error::Listen {
            addr: want.to_string(),
            source,
        };
        let listener = TcpListener::bind(want).map_err(listen_error)?;
        let addr = listener.local_addr().map_err(listen_error)?;
        listener.set_nonblocking(true).map_err(listen_error)?;
        Ok(Server {
            listener,
            addr,
            shared: Arc::new(Shared {
                host: addr.to_string(),
                file: options.design,
                body_limit: options.body_limit,
                session: Mutex::new(Session {
                    live,
                    last: None,
                    dirty: false,
                }),
            }),
        })
    }

    /// The address bound, `127.0.0.1:PORT`.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's address, `http://127.0.0.1:PORT/`.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Answers requests until the process ends.
    pub fn run(self) -> Result<(), Error> {
        self.run_until(std::future::pending())
    }

    /// Answers requests in a background thread until the handle is dropped.
    pub fn spawn(self) -> Result<Running, Error> {
        let url = self.url();
        let addr = self.addr;
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("embroider-serve".into())
            .spawn(move || {
                self.run_until(async {
                    // A send or a dropped sender both stop the server.
                    let _ = stopped.await;
                })
            })
            .map_err(|source| Error::Listen {
                addr: addr.to_string(),
                source,
            })?;
        Ok(Running {
            url,
            addr,
            stop: Some(stop),
            thread: Some(thread),
        })
    }

    fn run_until(
        self,
        shutdown: impl std::future::Future<Output = ()> + Send + 'static,
    ) -> Result<(), Error> {
        let listen_error = |source| Error::Listen {
            addr: self.addr.to_string(),
            source,
        };
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_io()
            .build()
            .map_err(listen_error)?;
        let app = router(Arc::clone(&self.shared));
        runtime.block_on(async move {
            let listener =
                tokio::net::TcpListener::from_std(self.listener).map_err(listen_error)?;
            axum::serve(listener, app)
                .with_graceful_shutdown(shutdown)
                .await
                .map_err(listen_error)
        })
    }
}

/// A server answering in a background thread ([`Server::spawn`]); dropping it stops it.
#[derive(Debug)]
pub struct Running {
    url: String,
    addr: SocketAddr,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<Result<(), Error>>>,
}

impl Running {
    /// The page's address, `http://127.0.0.1:PORT/`.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// The address bound.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The fixed routes: nothing else answers (404), and no route takes a file name.
fn router(shared: Arc<Shared>) -> Router {
    let limit = shared.body_limit;
    Router::new()
        .route(
            "/",
            get(|| async { asset(INDEX_HTML, "text/html; charset=utf-8") }),
        )
        .route(
            "/app.js",
            get(|| async { asset(APP_JS, "text/javascript; charset=utf-8") }),
        )
        .route(
            "/style.css",
            get(|| async { asset(STYLE_CSS, "text/css; charset=utf-8") }),
        )
        .route("/image", get(api::image))
        .route("/api/state", get(api::state))
        .route("/api/options", post(api::options))
        .route("/api/edit", post(api::edit))
        .route("/api/save", post(api::save))
        .route("/download/{format}", get(api::download))
        .fallback(|| async {
            api::ApiError::new(StatusCode::NOT_FOUND, "not found").into_response()
        })
        .layer(DefaultBodyLimit::max(limit))
        .layer(middleware::from_fn_with_state(Arc::clone(&shared), guard))
        .with_state(shared)
}

/// Refuses a request whose `Host` is not the address printed (DNS rebinding: a page on
/// `evil.example` resolving to 127.0.0.1 sends `Host: evil.example`), and marks every
/// answer as not to be cached or sniffed, with a policy that lets the page load nothing
/// from elsewhere.
async fn guard(State(shared): State<Arc<Shared>>, req: Request, next: Next) -> Response {
    let host = req.headers().get(header::HOST).map(HeaderValue::as_bytes);
    if host != Some(shared.host.as_bytes()) {
        return api::ApiError::new(
            StatusCode::FORBIDDEN,
            format!(
                "this server answers only requests to http://{} (Host header {})",
                shared.host,
                match host {
                    Some(h) => format!("{:?}", String::from_utf8_lossy(h)),
                    None => "missing".to_owned(),
                }
            ),
        )
        .into_response();
    }
    if let Some(why) = cross_site(&req, &shared.host) {
        return api::ApiError::new(
            StatusCode::FORBIDDEN,
            format!(
                "cross-site requests are refused ({why}); open http://{}/",
                shared.host
            ),
        )
        .into_response();
    }
    let mut response = next.run(req).await;
    let h = response.headers_mut();
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; \
             connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'",
        ),
    );
    response
}

/// Why `req` comes from another site's page, if it does: its `Origin` is not the page's
/// own, or the browser marks it `Sec-Fetch-Site: cross-site` or `same-site`. The Host check
/// cannot see this: a page on any site can send a request to `127.0.0.1:PORT`, Host and
/// all, and a plain-text POST needs no preflight (CSRF). Clients that are not browsers send
/// neither header and pass; a browser sends `Origin` on every POST and `Sec-Fetch-Site`
/// on every request.
fn cross_site(req: &Request, host: &str) -> Option<String> {
    let shown = |v: &HeaderValue| format!("{:?}", String::from_utf8_lossy(v.as_bytes()));
    if let Some(origin) = req.headers().get(header::ORIGIN)
        && origin.as_bytes() != format!("http://{host}").as_bytes()
    {
        return Some(format!("Origin {}", shown(origin)));
    }
    match req.headers().get("sec-fetch-site") {
        Some(site) if !matches!(site.as_bytes(), b"same-origin" | b"none") => {
            Some(format!("Sec-Fetch-Site {}", shown(site)))
        }
        _ => None,
    }
}

const INDEX_HTML: &str = include_str!("assets/index.html");
const APP_JS: &str = include_str!("assets/app.js");
const STYLE_CSS: &str = include_str!("assets/style.css");

fn asset(body: &'static str, content_type: &'static str) -> Response {
    (
        [(header::CONTENT_TYPE, HeaderValue::from_static(content_type))],
        Body::from(body),
    )
        .into_response()
}
