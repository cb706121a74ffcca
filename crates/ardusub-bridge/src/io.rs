//! The binary's sockets and serial port: bytes in (with their source) and frames out, nothing
//! else. A signal that interrupts a blocking read (EINTR) is "nothing received"; any other error
//! is handed to the session (neutral and the release are still attempted).

use crate::Fatal;
use ardusub_link::session::Source;
use std::io::{ErrorKind, Read as _, Write as _};
use std::net::{SocketAddr, TcpStream, UdpSocket};
use std::time::{Duration, Instant};

/// The link to the vehicle.
pub(crate) enum Link {
    /// UDP: the socket and, for udpout, where to send (udpin replies to the pinned vehicle).
    Udp {
        socket: UdpSocket,
        dest: Option<SocketAddr>,
    },
    /// A TCP connection (the vehicle, SITL, MAVProxy or BlueOS serving it).
    Tcp(TcpStream),
    /// A serial port (the autopilot's USB or a telemetry radio), 8N1, no flow control.
    Serial(serialport::TTYPort),
}

/// What one read gave.
pub(crate) enum Read {
    /// Nothing before the timeout (or a signal interrupted the wait).
    Nothing,
    /// This many bytes from this source.
    Bytes(usize, Source),
}

/// Errors that mean "nothing this time": a timeout, or a signal during the wait.
fn quiet(kind: ErrorKind) -> bool {
    matches!(
        kind,
        ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
    )
}

/// `ADDR:PORT` of `--connect`, resolved, or an error naming the flag.
fn address(connect: &str, addr: &str) -> Result<SocketAddr, Fatal> {
    use std::net::ToSocketAddrs as _;
    let bad = |why: String| Fatal(format!("--connect {connect:?}: {why}"));
    let (host, port) = addr
        .rsplit_once(':')
        .ok_or_else(|| bad("give ADDR:PORT".into()))?;
    let port: u16 = port
        .parse()
        .map_err(|_| bad(format!("the port {port:?} is not 0–65535")))?;
    (host.trim_matches(['[', ']']), port)
        .to_socket_addrs()
        .map_err(|e| bad(format!("the host {host:?}: {e}")))?
        .next()
        .ok_or_else(|| bad(format!("the host {host:?} has no address")))
}

impl Link {
    pub(crate) fn open(connect: &str, wait: Duration) -> Result<Self, Fatal> {
        let fail = |e: std::io::Error| Fatal(format!("--connect {connect:?}: {e}"));
        if let Some(addr) = connect.strip_prefix("udpin:") {
            let socket = UdpSocket::bind(address(connect, addr)?).map_err(fail)?;
            Ok(Self::Udp { socket, dest: None })
        } else if let Some(addr) = connect.strip_prefix("udpout:") {
            let to = address(connect, addr)?;
            let socket = UdpSocket::bind("0.0.0.0:0").map_err(fail)?;
            Ok(Self::Udp {
                socket,
                dest: Some(to),
            })
        } else if let Some(addr) = connect.strip_prefix("tcpout:") {
            let to = address(connect, addr)?;
            let stream = TcpStream::connect_timeout(&to, Duration::from_secs(5)).map_err(fail)?;
            stream.set_nodelay(true).map_err(fail)?;
            Ok(Self::Tcp(stream))
        } else if let Some(addr) = connect.strip_prefix("tcpin:") {
            Self::accept(connect, address(connect, addr)?, wait)
        } else if let Some(spec) = connect.strip_prefix("serial:") {
            let (path, baud) = spec
                .rsplit_once(':')
                .and_then(|(p, b)| Some((p, b.parse::<u32>().ok().filter(|&b| b > 0)?)))
                .ok_or_else(|| {
                    Fatal(format!(
                        "--connect {connect:?}: give serial:DEVICE:BAUD (e.g. serial:/dev/ttyACM0:115200)"
                    ))
                })?;
            let port = serialport::new(path, baud)
                .timeout(Duration::from_millis(10))
                .open_native()
                .map_err(|e| Fatal(format!("--connect {connect:?}: {e}")))?;
            Ok(Self::Serial(port))
        } else {
            Err(Fatal(format!(
                "--connect {connect:?}: give udpin:ADDR:PORT, udpout:ADDR:PORT, tcpout:ADDR:PORT, \
                 tcpin:ADDR:PORT or serial:DEVICE:BAUD"
            )))
        }
    }

    /// Serve one TCP client, which must connect within `wait`.
    fn accept(connect: &str, at: SocketAddr, wait: Duration) -> Result<Self, Fatal> {
        let fail = |e: std::io::Error| Fatal(format!("--connect {connect:?}: {e}"));
        let listener = std::net::TcpListener::bind(at).map_err(fail)?;
        listener.set_nonblocking(true).map_err(fail)?;
        let deadline = Instant::now() + wait;
        loop {
            match listener.accept() {
                Ok((stream, _)) => {
                    stream.set_nonblocking(false).map_err(fail)?;
                    stream.set_nodelay(true).map_err(fail)?;
                    return Ok(Self::Tcp(stream));
                }
                Err(e) if quiet(e.kind()) => {
                    if Instant::now() >= deadline {
                        return Err(Fatal(format!(
                            "--connect {connect:?}: no client connected within --wait"
                        )));
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
                Err(e) => return Err(fail(e)),
            }
        }
    }

    /// Waits at most `timeout` for bytes.
    ///
    /// # Errors
    /// The error's kind, for anything but a timeout or a signal.
    pub(crate) fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<Read, ErrorKind> {
        let result = match self {
            Self::Udp { socket, .. } => socket
                .set_read_timeout(Some(timeout))
                .and_then(|()| socket.recv_from(buf))
                .map(|(n, from)| Read::Bytes(n, Source::Address(from))),
            Self::Tcp(stream) => {
                stream
                    .set_read_timeout(Some(timeout))
                    .and_then(|()| stream.read(buf))
                    .map(|n| {
                        if n == 0 {
                            // The other end closed: no more telemetry (the failsafes see it go
                            // stale); do not spin.
                            std::thread::sleep(timeout);
                            Read::Nothing
                        } else {
                            Read::Bytes(n, Source::Stream)
                        }
                    })
            }
            Self::Serial(port) => {
                use serialport::SerialPort as _;
                port.set_timeout(timeout.max(Duration::from_millis(1)))
                    .map_err(std::io::Error::from)
                    .and_then(|()| port.read(buf))
                    .map(|n| {
                        if n == 0 {
                            Read::Nothing
                        } else {
                            Read::Bytes(n, Source::Stream)
                        }
                    })
            }
        };
        match result {
            Ok(r) => Ok(r),
            Err(e) if quiet(e.kind()) => Ok(Read::Nothing),
            Err(e) => Err(e.kind()),
        }
    }

    /// Sends one frame to the vehicle (UDP: to `udpout`'s address, else to `to`, the pinned
    /// vehicle; nothing before it is known).
    ///
    /// # Errors
    /// The error's kind (an interrupted send is retried once).
    pub(crate) fn send(&mut self, to: Option<SocketAddr>, frame: &[u8]) -> Result<(), ErrorKind> {
        let once = |link: &mut Self| -> std::io::Result<()> {
            match link {
                Self::Udp { socket, dest } => match dest.or(to) {
                    Some(addr) => socket.send_to(frame, addr).map(|_| ()),
                    None => Ok(()),
                },
                Self::Tcp(stream) => stream.write_all(frame),
                Self::Serial(port) => port.write_all(frame),
            }
        };
        match once(self) {
            Err(e) if e.kind() == ErrorKind::Interrupted => once(self).map_err(|e| e.kind()),
            r => r.map_err(|e| e.kind()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_signal_or_a_timeout_is_nothing_and_any_other_error_is_handed_on() {
        // EINTR (a signal during the blocking read) was a fatal "receive" error before issue 34.
        for kind in [
            ErrorKind::Interrupted,
            ErrorKind::WouldBlock,
            ErrorKind::TimedOut,
        ] {
            assert!(quiet(kind), "{kind:?}");
        }
        for kind in [
            ErrorKind::ConnectionRefused,
            ErrorKind::BrokenPipe,
            ErrorKind::ConnectionReset,
            ErrorKind::NotConnected,
        ] {
            assert!(!quiet(kind), "{kind:?}");
        }
    }

    #[test]
    fn a_closed_tcp_peer_is_an_error_on_sending_not_a_panic() {
        let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("a port");
        let addr = listener.local_addr().expect("its address");
        let mut link = Link::open(&format!("tcpout:{addr}"), Duration::from_secs(1))
            .map_err(|e| e.0)
            .expect("connects");
        drop(listener.accept().expect("accepted"));
        drop(listener);
        let mut buf = [0u8; 64];
        // The peer closed: reading gives nothing (the failsafes see the state go stale) …
        assert!(matches!(
            link.read(&mut buf, Duration::from_millis(10)),
            Ok(Read::Nothing)
        ));
        // … and sending fails with the error's kind within a few writes (the RST arrives).
        let failed = (0..50).any(|_| {
            std::thread::sleep(Duration::from_millis(5));
            link.send(None, &[0xFD; 40]).is_err()
        });
        assert!(failed, "sending to a closed peer never failed");
    }
}
