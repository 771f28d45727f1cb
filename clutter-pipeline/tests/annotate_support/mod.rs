//! Shared by the annotate tests: a copy of the shared APC bin with the
//! labels of frames 5–9 removed, a running `clutter annotate` on it, and a
//! minimal HTTP/1.1 client.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The shared bin, or `None` (skipped; an error under CI).
pub fn shared_bin() -> Option<PathBuf> {
    let dir = clutter_pipeline::shared_data_dir().join("apc2016-shelf-bin-b");
    if !dir.is_dir() {
        assert!(std::env::var_os("CI").is_none(), "shared data missing at {} under CI", dir.display());
        eprintln!("SKIPPED: shared data not found at {}", dir.display());
        return None;
    }
    Some(dir)
}

/// Copies the bin into `dst`, keeping the labels of frames 0–4 only.
pub fn copy_bin(src: &Path, dst: &Path) {
    let _ = std::fs::remove_dir_all(dst);
    for sub in ["", "raw", "segm"] {
        std::fs::create_dir_all(dst.join(sub)).unwrap();
        for e in std::fs::read_dir(src.join(sub)).unwrap() {
            let e = e.unwrap();
            let name = e.file_name().into_string().unwrap();
            let unlabelled = ["5", "6", "7", "8", "9"].iter().any(|i| name == format!("frame-00000{i}.segm.png"));
            if e.file_type().unwrap().is_file() && !unlabelled {
                std::fs::copy(e.path(), dst.join(sub).join(&name)).unwrap();
            }
        }
    }
}

/// A running server, killed on drop.
pub struct Served {
    child: Child,
    /// `127.0.0.1:PORT`.
    pub addr: String,
    /// The session token.
    pub token: String,
    /// The page URL.
    pub url: String,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts `clutter annotate --data DIR --port 0` and reads its first line.
pub fn serve(dir: &Path) -> Served {
    let mut child = Command::new(env!("CARGO_BIN_EXE_clutter"))
        .args(["annotate", "--data", dir.to_str().unwrap(), "--port", "0"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let url = line.trim().strip_prefix("annotate: ").unwrap_or_else(|| panic!("first line {line:?}")).to_owned();
    let rest = url.strip_prefix("http://").unwrap();
    let (addr, query) = rest.split_once("/?token=").unwrap();
    Served { child, addr: addr.to_owned(), token: query.to_owned(), url }
}

/// A response: status, headers (lower-case names), body.
pub struct Reply {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Reply {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_str())
    }
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|_| panic!("not JSON: {}", String::from_utf8_lossy(&self.body)))
    }
}

/// Sends one request (`Connection: close`) with the given header lines.
pub fn request(addr: &str, method: &str, path: &str, headers: &[(&str, &str)], body: &[u8]) -> Reply {
    let mut s = TcpStream::connect(addr).unwrap();
    let mut head = format!("{method} {path} HTTP/1.1\r\nConnection: close\r\nContent-Length: {}\r\n", body.len());
    for (n, v) in headers {
        head += &format!("{n}: {v}\r\n");
    }
    head += "\r\n";
    s.write_all(head.as_bytes()).unwrap();
    // The server may refuse before reading all of a large body.
    let _ = s.write_all(body);
    let mut raw = Vec::new();
    let _ = s.read_to_end(&mut raw);
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").expect("a response head");
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let mut lines = head.lines();
    let status = lines.next().unwrap().split(' ').nth(1).unwrap().parse().unwrap();
    let headers = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_owned()))
        .collect();
    Reply { status, headers, body: raw[split + 4..].to_vec() }
}

impl Served {
    /// A request with the right Host header and token.
    pub fn call(&self, method: &str, path: &str, extra: &[(&str, &str)], body: &[u8]) -> Reply {
        let bearer = format!("Bearer {}", self.token);
        let mut headers = vec![("Host", self.addr.as_str()), ("Authorization", bearer.as_str())];
        headers.extend_from_slice(extra);
        request(&self.addr, method, path, &headers, body)
    }
}
