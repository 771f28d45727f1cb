//! `clutter annotate`: a local web app to label the frames of a
//! toolbox-layout folder pixel-wise, with labels carried across views.
//!
//! The server binds to loopback unless told otherwise, serves one embedded
//! page (plain HTML, JS and canvas; nothing is fetched from the network),
//! and answers a small JSON / PNG API. Every request needs the session
//! token (`Authorization: Bearer TOKEN` or `?token=TOKEN`) and a `Host`
//! header naming the server, so other web pages open in the same browser
//! cannot reach it. Nothing outside the folder is read or written.
//!
//! | request | answer |
//! |---|---|
//! | `GET /api/frames` | `{"frames": [{"id", "labelled", "difficult"}], "classes", "objects", "width", "height"}` |
//! | `GET /api/frames/{id}/color` · `/depth` | colour PNG · false-colour depth PNG |
//! | `GET /api/frames/{id}/labels` | label PNG (value = 6 × 1-based class index), `ETag` = version |
//! | `PUT /api/frames/{id}/labels` + `If-Match` | `{"version"}`, or 409 when the file changed |
//! | `PUT /api/frames/{id}/difficult` `{"classes"}` | `{"classes"}`: the frame's difficult classes (`segm/NAME.difficult.txt`, left out of detection metrics) |
//! | `GET /api/frames/{id}/segments` | RGB-D proposals as a 16-bit PNG of segment ids |
//! | `POST /api/propagate` `{"from", "to"}` | `{"done", "ms"}` |
//! | `GET /api/frames/{id}/proposed` | the carried labels as a label PNG |

pub mod store;

use std::io::Read;
use std::net::IpAddr;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use serde_json::json;
use tiny_http::{Header, Method, Request, Response, Server};

pub use store::{ApiError, EMPTY_VERSION, FrameStore};

/// Largest request body accepted (bytes).
pub const MAX_BODY_BYTES: usize = 32 << 20;

/// The embedded page.
const PAGE: &str = include_str!("page.html");

/// Where and what to serve.
#[derive(Debug, Clone)]
pub struct AnnotateOptions {
    /// The toolbox-layout folder.
    pub data: PathBuf,
    /// Interface to bind (loopback by default).
    pub host: IpAddr,
    /// Port (0 = any free one).
    pub port: u16,
    /// Class list file (one name per line, `#` comments); default: the
    /// picking setup's 39 APC 2016 classes.
    pub classes: Option<PathBuf>,
}

/// Reads a class list: one name per line, blank lines and `#` comments
/// skipped.
///
/// # Errors
/// An unreadable file, or one without names or with a name twice.
pub fn read_class_list(path: &std::path::Path) -> anyhow::Result<Vec<String>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let names: Vec<String> =
        text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')).map(str::to_owned).collect();
    anyhow::ensure!(!names.is_empty(), "{}: no class names", path.display());
    for (i, n) in names.iter().enumerate() {
        anyhow::ensure!(!names[..i].contains(n), "{}: class {n:?} is listed twice", path.display());
    }
    Ok(names)
}

/// A running annotation server.
pub struct Annotator {
    server: Arc<Server>,
    store: Arc<FrameStore>,
    token: String,
    allowed_hosts: Vec<String>,
    /// `http://HOST:PORT/?token=TOKEN`.
    pub url: String,
}

impl Annotator {
    /// Opens the folder and binds the socket.
    ///
    /// # Errors
    /// A folder that cannot be opened, a bad class list, a port in use.
    pub fn bind(opts: &AnnotateOptions) -> anyhow::Result<Self> {
        let classes = match &opts.classes {
            Some(p) => read_class_list(p)?,
            None => crate::setup::Setup::named("picking")?.classes,
        };
        let store = Arc::new(FrameStore::open(&opts.data, classes)?);
        let server = Server::http((opts.host, opts.port))
            .map_err(|e| anyhow::anyhow!("cannot listen on {}:{}: {e}", opts.host, opts.port))?;
        let port = server.server_addr().to_ip().context("an IP listener")?.port();
        let host = match opts.host {
            IpAddr::V6(a) => format!("[{a}]"),
            IpAddr::V4(a) => a.to_string(),
        };
        let mut allowed_hosts = vec![format!("{host}:{port}")];
        if opts.host.is_loopback() {
            allowed_hosts.extend([format!("localhost:{port}"), format!("127.0.0.1:{port}"), format!("[::1]:{port}")]);
        }
        let token = new_token()?;
        let url = format!("http://{host}:{port}/?token={token}");
        Ok(Annotator { server: Arc::new(server), store, token, allowed_hosts, url })
    }

    /// Answers requests until the process ends, on `threads` threads.
    pub fn run(self, threads: usize) {
        let me = Arc::new(self);
        let workers: Vec<_> = (0..threads.max(1))
            .map(|_| {
                let me = Arc::clone(&me);
                std::thread::spawn(move || {
                    while let Ok(request) = me.server.recv() {
                        me.handle(request);
                    }
                })
            })
            .collect();
        for w in workers {
            let _ = w.join();
        }
    }

    fn handle(&self, mut request: Request) {
        let response = match self.route(&mut request) {
            Ok(r) => r,
            Err(e) => json_response(e.status, &json!({"error": e.message})),
        };
        // The client may have gone; nothing to do then.
        let _ = request.respond(response);
    }

    fn route(&self, request: &mut Request) -> Result<Response<std::io::Cursor<Vec<u8>>>, ApiError> {
        let host = header(request, "Host").unwrap_or_default();
        if !self.allowed_hosts.iter().any(|h| h.eq_ignore_ascii_case(&host)) {
            return Err(ApiError::new(403, format!("Host header {host:?} does not name this server")));
        }
        let url = request.url().to_owned();
        let (path, query) = url.split_once('?').unwrap_or((&url, ""));
        let query_token = query.split('&').find_map(|kv| kv.strip_prefix("token="));
        let bearer = header(request, "Authorization").and_then(|v| v.strip_prefix("Bearer ").map(str::to_owned));
        let given = bearer.as_deref().or(query_token).unwrap_or("");
        if !same_secret(given, &self.token) {
            return Err(ApiError::new(401, "missing or wrong token (Authorization: Bearer TOKEN or ?token=TOKEN)"));
        }
        let parts: Vec<&str> = path.split('/').skip(1).collect();
        if parts.iter().any(|p| p.is_empty() && parts.len() > 1 || *p == ".." || *p == "." || p.contains(['\\', '%'])) {
            return Err(ApiError::new(400, format!("bad path {path:?}")));
        }
        let method = request.method().clone();
        let store = &self.store;
        match (&method, parts.as_slice()) {
            (Method::Get, [""]) => Ok(bytes_response(200, PAGE.as_bytes().to_vec(), "text/html; charset=utf-8")),
            (Method::Get, ["api", "frames"]) => Ok(json_response(200, &store.frames_json()?)),
            (Method::Get, ["api", "frames", id, "color"]) => Ok(png(store.color_png(id)?)),
            (Method::Get, ["api", "frames", id, "depth"]) => Ok(png(store.depth_png(id)?)),
            (Method::Get, ["api", "frames", id, "segments"]) => {
                Ok(png(store.segments_png(id, query.split('&').any(|kv| kv == "encoding=rgb"))?))
            }
            (Method::Get, ["api", "frames", id, "proposed"]) => Ok(png(store.proposed_png(id)?)),
            (Method::Get, ["api", "frames", id, "labels"]) => {
                let (bytes, version) = store.labels(id)?;
                Ok(png(bytes).with_header(make_header("ETag", &format!("\"{version}\""))))
            }
            (Method::Put, ["api", "frames", id, "labels"]) => {
                let if_match = header(request, "If-Match")
                    .ok_or_else(|| ApiError::new(428, "a save needs If-Match with the version it is based on"))?;
                let body = read_body(request)?;
                let version = store.put_labels(id, &body, &if_match)?;
                Ok(json_response(200, &json!({"version": version}))
                    .with_header(make_header("ETag", &format!("\"{version}\""))))
            }
            (Method::Put, ["api", "frames", id, "difficult"]) => {
                let body = read_body(request)?;
                let req: DifficultRequest = serde_json::from_slice(&body)
                    .map_err(|e| ApiError::new(400, format!("bad difficult request: {e}")))?;
                Ok(json_response(200, &json!({"classes": store.put_difficult(id, &req.classes)?})))
            }
            (Method::Post, ["api", "propagate"]) => {
                let body = read_body(request)?;
                let req: PropagateRequest = serde_json::from_slice(&body)
                    .map_err(|e| ApiError::new(400, format!("bad propagate request: {e}")))?;
                let (done, ms) = store.propagate(&req.from, &req.to)?;
                Ok(json_response(200, &json!({"done": done, "ms": ms})))
            }
            (_, ["api", ..]) | (_, [""]) => Err(ApiError::new(404, format!("no {method} {path}"))),
            _ => Err(ApiError::new(404, format!("no {path}"))),
        }
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct DifficultRequest {
    classes: Vec<String>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PropagateRequest {
    from: Vec<String>,
    to: Vec<String>,
}

/// Binds, prints `annotate: URL` as the first line of stdout, warns on
/// stderr when bound beyond loopback, and serves until killed.
///
/// # Errors
/// As [`Annotator::bind`].
pub fn serve(opts: &AnnotateOptions) -> anyhow::Result<()> {
    let annotator = Annotator::bind(opts)?;
    println!("annotate: {}", annotator.url);
    if !opts.host.is_loopback() {
        eprintln!(
            "warning: listening on {} — anyone who can reach this address and has the token can edit {}",
            opts.host,
            opts.data.display()
        );
    }
    use std::io::Write;
    let _ = std::io::stdout().flush();
    annotator.run(4);
    Ok(())
}

fn header(request: &Request, name: &'static str) -> Option<String> {
    request.headers().iter().find(|h| h.field.equiv(name)).map(|h| h.value.as_str().to_owned())
}

fn read_body(request: &mut Request) -> Result<Vec<u8>, ApiError> {
    if request.body_length().is_some_and(|n| n > MAX_BODY_BYTES) {
        return Err(ApiError::new(413, format!("request body over {MAX_BODY_BYTES} bytes")));
    }
    let mut body = Vec::new();
    request
        .as_reader()
        .take(MAX_BODY_BYTES as u64 + 1)
        .read_to_end(&mut body)
        .map_err(|e| ApiError::new(400, format!("cannot read the request body: {e}")))?;
    if body.len() > MAX_BODY_BYTES {
        return Err(ApiError::new(413, format!("request body over {MAX_BODY_BYTES} bytes")));
    }
    Ok(body)
}

fn make_header(name: &str, value: &str) -> Header {
    Header::from_bytes(name.as_bytes(), value.as_bytes()).expect("ASCII header")
}

fn bytes_response(status: u16, bytes: Vec<u8>, content_type: &str) -> Response<std::io::Cursor<Vec<u8>>> {
    Response::from_data(bytes)
        .with_status_code(status)
        .with_header(make_header("Content-Type", content_type))
        .with_header(make_header("Cache-Control", "no-store"))
        .with_header(make_header("X-Content-Type-Options", "nosniff"))
}

fn png(bytes: Vec<u8>) -> Response<std::io::Cursor<Vec<u8>>> {
    bytes_response(200, bytes, "image/png")
}

fn json_response(status: u16, value: &serde_json::Value) -> Response<std::io::Cursor<Vec<u8>>> {
    bytes_response(status, value.to_string().into_bytes(), "application/json")
}

/// Compares two secrets in time independent of where they differ.
fn same_secret(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// 128 random bits from the operating system, as hex.
fn new_token() -> anyhow::Result<String> {
    use rand::TryRng;
    let mut bytes = [0u8; 16];
    rand::rngs::SysRng
        .try_fill_bytes(&mut bytes)
        .map_err(|e| anyhow::anyhow!("no OS randomness for the token: {e}"))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_lists_and_secrets() {
        let dir = std::env::temp_dir().join(format!("annotate-classes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("classes.txt");
        std::fs::write(&p, "# tools\nhammer\n\n  drill \nsaw\n").unwrap();
        assert_eq!(read_class_list(&p).unwrap(), ["hammer", "drill", "saw"]);
        std::fs::write(&p, "hammer\nsaw\nhammer\n").unwrap();
        assert!(read_class_list(&p).unwrap_err().to_string().contains("listed twice"));
        std::fs::write(&p, "# nothing\n\n").unwrap();
        assert!(read_class_list(&p).unwrap_err().to_string().contains("no class names"));
        assert!(read_class_list(&dir.join("missing.txt")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(same_secret("abc", "abc") && !same_secret("abc", "abd") && !same_secret("abc", "ab"));
        let (a, b) = (new_token().unwrap(), new_token().unwrap());
        assert_eq!(a.len(), 32);
        assert_ne!(a, b);
    }
}
