//! # The live view's web server (shell): the page over HTTP, frames over a WebSocket
//!
//! `GET /` serves the self-contained page (HTML, CSS and JS embedded in the binary: no CDN,
//! no other request). `GET /ws` upgrades to a WebSocket: the client first gets the model's
//! `hello` (history), then one `frame` per tick (`frame_hz`, 30 by default) with the samples
//! since its last frame, at most `budget` of them ([`super::model`]). Anything else: 404
//! (405 for other methods).
//!
//! One thread accepts (polling the stop flag every 50 ms); each connection gets a thread of
//! its own (at most [`MAX_CLIENTS`] WebSockets, 503 beyond). A client has its own cursor:
//! a slow browser only makes its own next frame cover more (thinned to the budget) —
//! nothing is queued for it, the simulation is never waited for, and a client whose socket
//! accepts nothing for [`WRITE_TIMEOUT`] is dropped (the page reconnects by itself).
//!
//! HTTP is a minimal HTTP/1.1 GET handler (the request head is peeked, ≤ 8 KiB within 5 s,
//! then either answered and closed, or handed to `tungstenite::accept` for the standard
//! RFC 6455 handshake); the WebSocket is `tungstenite`, blocking, on std threads.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tungstenite::Message;

use super::feeds::lock;
use super::model::ViewState;

/// The page.
pub const PAGE: &str = include_str!("page.html");
/// WebSocket clients served at once.
pub const MAX_CLIENTS: usize = 8;
/// A client whose socket takes nothing for this long is dropped.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(10);
/// Largest request head read.
const MAX_HEAD: usize = 8 * 1024;
/// Time a client has to send its request head.
const HEAD_TIMEOUT: Duration = Duration::from_secs(5);

/// What every connection shares.
#[derive(Debug, Clone)]
pub struct App {
    /// The model.
    pub state: Arc<Mutex<ViewState>>,
    /// Wall-clock origin (the model's wall times).
    pub origin: Instant,
    /// Frames per second per client.
    pub frame_hz: f64,
    /// Samples per frame at most.
    pub budget: usize,
    /// WebSocket clients connected now.
    pub clients: Arc<AtomicUsize>,
    /// Raised when the view stops.
    pub stop: Arc<AtomicBool>,
}

/// A parsed request line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RequestLine {
    /// `GET`, …
    pub method: String,
    /// The path without the query.
    pub path: String,
}

/// The request head's length (through the blank line) and its request line, if `buf`
/// holds a whole head.
pub fn parse_head(buf: &[u8]) -> Option<(usize, RequestLine)> {
    let end = buf.windows(4).position(|w| w == b"\r\n\r\n")? + 4;
    let head = std::str::from_utf8(&buf[..end]).ok()?;
    let line = head.lines().next()?;
    let mut parts = line.split(' ');
    let method = parts.next()?.to_string();
    let target = parts.next()?;
    let path = target.split('?').next().unwrap_or(target).to_string();
    Some((end, RequestLine { method, path }))
}

/// Peeks at the stream until a whole request head is there (≤ [`MAX_HEAD`], within
/// [`HEAD_TIMEOUT`]).
fn peek_head(stream: &TcpStream) -> Option<(usize, RequestLine)> {
    let deadline = Instant::now() + HEAD_TIMEOUT;
    let mut buf = vec![0u8; MAX_HEAD];
    loop {
        let n = stream.peek(&mut buf).ok()?;
        if n == 0 {
            return None; // closed
        }
        if let Some(h) = parse_head(&buf[..n]) {
            return Some(h);
        }
        if n == MAX_HEAD || Instant::now() >= deadline {
            return None;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn respond(mut stream: TcpStream, head_len: usize, status: &str, kind: &str, body: &[u8]) {
    let mut head = vec![0u8; head_len];
    let _ = stream.read_exact(&mut head);
    let _ = write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\n\
         Cache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let _ = stream.write_all(body);
    let _ = stream.flush();
}

fn handle(stream: TcpStream, app: App) {
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_read_timeout(Some(HEAD_TIMEOUT));
    let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
    let Some((len, req)) = peek_head(&stream) else {
        return;
    };
    let text = "text/plain; charset=utf-8";
    match (req.method.as_str(), req.path.as_str()) {
        ("GET", "/" | "/index.html") => respond(
            stream,
            len,
            "200 OK",
            "text/html; charset=utf-8",
            PAGE.as_bytes(),
        ),
        ("GET", "/ws") => {
            if app.clients.fetch_add(1, Ordering::SeqCst) >= MAX_CLIENTS {
                app.clients.fetch_sub(1, Ordering::SeqCst);
                respond(
                    stream,
                    len,
                    "503 Service Unavailable",
                    text,
                    b"too many viewers\n",
                );
                return;
            }
            websocket(stream, &app);
            app.clients.fetch_sub(1, Ordering::SeqCst);
        }
        ("GET", _) => respond(stream, len, "404 Not Found", text, b"not found\n"),
        _ => respond(stream, len, "405 Method Not Allowed", text, b"GET only\n"),
    }
}

fn websocket(stream: TcpStream, app: &App) {
    let Ok(mut ws) = tungstenite::accept(stream) else {
        return;
    };
    let wall = || app.origin.elapsed().as_secs_f64();
    let (hello, mut cursor) = lock(&app.state).hello(wall());
    if ws.send(Message::Text(hello.into())).is_err() {
        return;
    }
    let period = Duration::from_secs_f64(1.0 / app.frame_hz.clamp(1.0, 120.0));
    let mut next = Instant::now() + period;
    loop {
        // Until the next frame is due, read what the client sends (the read timeout is the
        // wait); a close or a broken socket ends the client.
        loop {
            let now = Instant::now();
            if now >= next {
                break;
            }
            let _ = ws.get_ref().set_read_timeout(Some(next - now));
            match ws.read() {
                Ok(Message::Close(_)) => return,
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    break
                }
                Err(_) => return,
            }
        }
        next = (next + period).max(Instant::now());
        if app.stop.load(Ordering::Relaxed) {
            let _ = ws.close(None);
            let _ = ws.flush();
            return;
        }
        let (frame, c) = lock(&app.state).frame(cursor, app.budget, wall());
        cursor = c;
        if ws.send(Message::Text(frame.into())).is_err() {
            return;
        }
    }
}

/// Accepts connections on `listener` until `stop` rises (blocks: run it on its own thread).
pub fn serve(listener: TcpListener, app: App) -> std::io::Result<()> {
    listener.set_nonblocking(true)?;
    while !app.stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, _)) => {
                let app = app.clone();
                let _ = std::thread::Builder::new()
                    .name("view-client".into())
                    .spawn(move || handle(stream, app));
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(50));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_heads() {
        let (n, r) = parse_head(b"GET /ws?x=1 HTTP/1.1\r\nHost: a\r\n\r\nrest").unwrap();
        assert_eq!(n, 33);
        assert_eq!(r.method, "GET");
        assert_eq!(r.path, "/ws");
        assert!(parse_head(b"GET / HTTP/1.1\r\nHost: a\r\n").is_none());
    }
}
