//! Socket tests on 127.0.0.1 with ephemeral ports: UDP peers, TCP framing.

use crate::gcs_common;

use std::net::{SocketAddr, UdpSocket as StdUdp};
use std::time::Duration;

use autopilot::gcs::messages::GcsInbound;
use autopilot::link::gcs_codec::{DecodedFrame, FrameStream};
use autopilot::link::gcs_socket::{GcsLink, GcsLinkConfig, UdpEndpoint};
use gcs_common::Vehicle;
use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
    PARAM_REQUEST_LIST_DATA,
};
use mavlink::{MavHeader, MavlinkReader};

fn local(port: u16) -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], port))
}

fn gcs_bytes(msg: &MavMessage) -> Vec<u8> {
    let mut v = Vec::new();
    let h = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    mavlink::write_v2_msg(&mut v, h, msg).expect("encode");
    v
}

fn gcs_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// Run the vehicle loop for `secs` of wall time: sim time follows wall time.
async fn run_vehicle(link: &mut GcsLink, v: &mut Vehicle, secs: f64) {
    let start = tokio::time::Instant::now();
    let mut tick = tokio::time::interval(Duration::from_millis(4));
    loop {
        tick.tick().await;
        let now = start.elapsed().as_secs_f64();
        if now > secs {
            return;
        }
        while let Some(f) = link.try_recv() {
            for (d, m) in v.handle(now, &f) {
                link.send(d, &m);
            }
        }
        v.gcs.set_comm_errors(link.decode_errors() as u32);
        for (d, m) in v.poll(now) {
            link.send(d, &m);
        }
    }
}

/// A link with only the TCP server, on an ephemeral port, and that port.
async fn tcp_only_link() -> (GcsLink, SocketAddr) {
    let cfg = GcsLinkConfig {
        udp: vec![],
        tcp_listen: Some(local(0)),
        ..GcsLinkConfig::default()
    };
    let link = GcsLink::start(&cfg, 1, 1).await.expect("start");
    let addr = link.tcp_addr().expect("tcp");
    (link, addr)
}

fn decode_all(bytes: &[u8]) -> Vec<MavMessage> {
    let mut r = MavlinkReader::new(bytes);
    let mut out = Vec::new();
    while let Ok((_, m)) = r.read_any_message::<MavMessage>() {
        out.push(m);
    }
    out
}

fn recv_messages(sock: &StdUdp, for_ms: u64) -> Vec<MavMessage> {
    sock.set_read_timeout(Some(Duration::from_millis(50)))
        .expect("timeout");
    let deadline = std::time::Instant::now() + Duration::from_millis(for_ms);
    let mut out = Vec::new();
    let mut buf = [0u8; 2048];
    while std::time::Instant::now() < deadline {
        if let Ok((n, _)) = sock.recv_from(&mut buf) {
            out.extend(decode_all(&buf[..n]));
        }
    }
    out
}

#[tokio::test]
async fn udp_sends_first_and_answers_two_peers() {
    // Given: a ground station listening where the vehicle sends by default, and a second
    // client that only speaks after the vehicle is up.
    let qgc = StdUdp::bind(local(0)).expect("bind");
    let cfg = GcsLinkConfig {
        udp: vec![UdpEndpoint {
            bind: local(0),
            default_remote: Some(qgc.local_addr().expect("addr")),
        }],
        tcp_listen: None,
        ..GcsLinkConfig::default()
    };
    let mut link = GcsLink::start(&cfg, 1, 1).await.expect("start");
    let vehicle_addr = link.udp_addrs()[0];
    let script = StdUdp::bind(local(0)).expect("bind");
    let mut v = Vehicle::new();

    // When: both send a PARAM_REQUEST_LIST after the vehicle starts.
    let req = gcs_bytes(&MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
    }));
    let listeners = tokio::task::spawn_blocking(move || {
        // The default remote hears heartbeats before it ever sent anything.
        let early = recv_messages(&qgc, 1300);
        qgc.send_to(&req, vehicle_addr).expect("send");
        script.send_to(&req, vehicle_addr).expect("send");
        let a = recv_messages(&qgc, 800);
        let b = recv_messages(&script, 800);
        (early, a, b)
    });
    run_vehicle(&mut link, &mut v, 4.0).await;
    let (early, a, b) = listeners.await.expect("join");

    // Then: heartbeats reached the silent station, and both peers got the full list.
    assert!(early.iter().any(
        |m| matches!(m, MavMessage::HEARTBEAT(h) if h.autopilot == MavAutopilot::MAV_AUTOPILOT_PX4)
    ));
    let n = v.reg.len();
    for got in [&a, &b] {
        let params: Vec<u16> = got
            .iter()
            .filter_map(|m| match m {
                MavMessage::PARAM_VALUE(p) => Some(p.param_index),
                _ => None,
            })
            .collect();
        assert_eq!(params.len(), n, "each peer gets every parameter once");
        assert_eq!(params, (0..n as u16).collect::<Vec<_>>());
    }
    assert_eq!(link.peer_count(), 2);
}

#[tokio::test]
async fn tcp_client_gets_heartbeats_and_split_frames_decode() {
    // Given: the TCP server on an ephemeral port.
    let (mut link, addr) = tcp_only_link().await;
    let mut v = Vehicle::new();

    // When: a client connects and writes a PARAM_REQUEST_LIST one byte at a time, after
    // a heartbeat split in two writes with garbage in front.
    let client = tokio::task::spawn_blocking(move || {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(addr).expect("connect");
        s.set_nodelay(true).expect("nodelay");
        let hb = gcs_bytes(&gcs_heartbeat());
        s.write_all(&[0x00, 0x55]).expect("w");
        s.write_all(&hb[..7]).expect("w");
        std::thread::sleep(Duration::from_millis(30));
        s.write_all(&hb[7..]).expect("w");
        let req = gcs_bytes(&MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 0,
        }));
        for b in &req {
            s.write_all(std::slice::from_ref(b)).expect("w");
            std::thread::sleep(Duration::from_millis(2));
        }
        s.set_read_timeout(Some(Duration::from_millis(100)))
            .expect("timeout");
        let mut all = Vec::new();
        let mut buf = [0u8; 4096];
        let deadline = std::time::Instant::now() + Duration::from_millis(2200);
        while std::time::Instant::now() < deadline {
            if let Ok(n) = s.read(&mut buf) {
                all.extend_from_slice(&buf[..n]);
            }
        }
        all
    });
    run_vehicle(&mut link, &mut v, 3.5).await;
    let bytes = client.await.expect("join");

    // Then: the stream decodes into heartbeats and the whole parameter list.
    let msgs = decode_all(&bytes);
    let hbs = msgs
        .iter()
        .filter(|m| matches!(m, MavMessage::HEARTBEAT(_)))
        .count();
    assert!(hbs >= 2, "heartbeats over TCP: {hbs}");
    let params = msgs
        .iter()
        .filter(|m| matches!(m, MavMessage::PARAM_VALUE(_)))
        .count();
    assert_eq!(params, v.reg.len(), "the byte-by-byte request was decoded");
    assert_eq!(
        link.decode_errors(),
        0,
        "garbage bytes are not frame errors"
    );
}

#[tokio::test]
async fn a_tcp_reader_behind_on_telemetry_still_gets_its_replies_and_events() {
    use autopilot::commander::status::StatusText;
    use autopilot::gcs::messages::{Destination, GcsOutbound};
    use std::io::{Read, Write};
    // Given a TCP client that sent a HEARTBEAT and then stops reading
    let (mut link, addr) = tcp_only_link().await;
    let mut s = std::net::TcpStream::connect(addr).expect("connect");
    s.write_all(&gcs_bytes(&gcs_heartbeat())).expect("w");
    let from = tokio::time::timeout(Duration::from_secs(5), link.recv())
        .await
        .expect("the heartbeat arrives")
        .expect("a frame")
        .from;
    // When telemetry floods it until the connection's telemetry queue overflows (the
    // kernel's socket buffers full first: nothing is read), then a reply to it and a
    // broadcast event (the regression: the soak's TCP clients lost COMMAND_ACKs and
    // PARAM_VALUE echoes queued behind 256 telemetry frames)
    let telemetry = GcsOutbound::SystemTime {
        time_unix_usec: 0,
        time_boot_ms: 0,
    };
    let mut sent = 0u64;
    while link.tcp_dropped() == 0 && sent < 5_000_000 {
        link.send(Destination::All, &telemetry);
        sent += 1;
        if sent % 256 == 0 {
            tokio::task::yield_now().await;
        }
    }
    assert!(link.tcp_dropped() > 0, "{sent} frames, none dropped");
    link.send(
        Destination::Peer(from),
        &GcsOutbound::CommandAck {
            command: 400,
            result: 0,
            target_system: 255,
            target_component: 190,
        },
    );
    link.send(
        Destination::All,
        &GcsOutbound::StatusText(StatusText::new(4, "event after the flood")),
    );
    let dropped = link.tcp_dropped();
    // Then, reading it all, the client finds both: only telemetry was dropped
    let bytes = tokio::task::spawn_blocking(move || {
        s.set_read_timeout(Some(Duration::from_millis(300)))
            .expect("timeout");
        let mut all = Vec::new();
        let mut buf = vec![0u8; 1 << 16];
        while let Ok(n) = s.read(&mut buf) {
            if n == 0 {
                break;
            }
            all.extend_from_slice(&buf[..n]);
        }
        all
    })
    .await
    .expect("join");
    let msgs = decode_all(&bytes);
    assert!(
        msgs.iter()
            .any(|m| matches!(m, MavMessage::COMMAND_ACK(a) if a.command as u16 == 400)),
        "no COMMAND_ACK among {} frames",
        msgs.len()
    );
    assert!(
        msgs.iter().any(|m| matches!(m, MavMessage::STATUSTEXT(t)
            if t.text.to_str().is_ok_and(|x| x.contains("event after the flood")))),
        "no STATUSTEXT among {} frames",
        msgs.len()
    );
    assert_eq!(
        link.tcp_dropped(),
        dropped,
        "the reply and the event were not dropped"
    );
}

#[tokio::test]
async fn silent_peers_are_dropped_after_the_timeout() {
    // Given: a link with a 0.2 s peer timeout and one peer that spoke once.
    let cfg = GcsLinkConfig {
        udp: vec![UdpEndpoint {
            bind: local(0),
            default_remote: None,
        }],
        tcp_listen: None,
        peer_timeout_s: 0.2,
        ..GcsLinkConfig::default()
    };
    let mut link = GcsLink::start(&cfg, 1, 1).await.expect("start");
    let peer = StdUdp::bind(local(0)).expect("bind");
    peer.send_to(&gcs_bytes(&gcs_heartbeat()), link.udp_addrs()[0])
        .expect("send");
    let f = tokio::time::timeout(Duration::from_secs(2), link.recv())
        .await
        .expect("in time")
        .expect("frame");
    assert!(matches!(f.msg, GcsInbound::Heartbeat { .. }));
    assert_eq!(link.peer_count(), 1);
    // When: it stays silent longer than the timeout and the vehicle broadcasts.
    tokio::time::sleep(Duration::from_millis(300)).await;
    let mut v = Vehicle::new();
    for (d, m) in v.poll(0.0) {
        link.send(d, &m);
    }
    // Then: it is no longer a peer.
    assert_eq!(link.peer_count(), 0);
}

#[test]
fn frame_stream_reassembles_across_arbitrary_splits() {
    // Given: two frames back to back with garbage around them.
    let mut bytes = vec![0xFD, 0x01];
    bytes.extend(gcs_bytes(&gcs_heartbeat()));
    bytes.extend([7u8, 8, 9]);
    bytes.extend(gcs_bytes(&MavMessage::PARAM_REQUEST_LIST(
        PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
        },
    )));
    // When: fed in every possible two-piece split.
    for cut in 0..bytes.len() {
        let mut s = FrameStream::new();
        let mut got: Vec<DecodedFrame> = Vec::new();
        for part in [&bytes[..cut], &bytes[cut..]] {
            s.push(part);
            while let Some(r) = s.next_frame() {
                if let Ok(f) = r {
                    got.push(f);
                }
            }
        }
        // Then: exactly the two messages come out.
        assert_eq!(got.len(), 2, "cut at {cut}");
        assert!(matches!(
            got[0].msg,
            GcsInbound::Heartbeat { mav_type: 6, .. }
        ));
        assert!(matches!(got[1].msg, GcsInbound::ParamRequestList));
    }
}

/// A live vehicle for a manual check with a real client (pymavlink): sends to
/// 127.0.0.1:14550, TCP on 127.0.0.1:5760 (`GCS_LIVE_UDP`, `GCS_LIVE_TCP` change them);
/// `GCS_LIVE_SECS` sets how long it runs.
#[tokio::test]
#[ignore = "manual: run with a pymavlink client"]
async fn live_vehicle_for_pymavlink() {
    let secs: f64 = std::env::var("GCS_LIVE_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30.0);
    let port = |var: &str, default: u16| -> u16 {
        std::env::var(var)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    };
    let cfg = GcsLinkConfig {
        udp: vec![UdpEndpoint {
            bind: local(0),
            default_remote: Some(local(port("GCS_LIVE_UDP", 14550))),
        }],
        tcp_listen: Some(local(port("GCS_LIVE_TCP", 5760))),
        ..GcsLinkConfig::default()
    };
    let mut link = GcsLink::start(&cfg, 1, 1).await.expect("start");
    let mut v = Vehicle::new();
    run_vehicle(&mut link, &mut v, secs).await;
}
