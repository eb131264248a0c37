//! `balbot-foxglove-client ADDR`: a Foxglove WebSocket client that
//! subscribes to every channel a server advertises and reads until the
//! connection ends — the watcher `balbot bench-observers` puts beside a run.

use anyhow::{bail, Result};
use std::time::Duration;

fn main() -> std::process::ExitCode {
    let Some(addr) = std::env::args().nth(1) else {
        balbot_runtime::tell!("usage: balbot-foxglove-client HOST:PORT");
        return balbot_wire::exit::Exit::BadInput.into();
    };
    match client(&addr) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            balbot_runtime::tell!("balbot-foxglove-client: error: {e:#}");
            balbot_wire::exit::Exit::BadInput.into()
        }
    }
}

/// Subscribe to every advertised channel on a Foxglove server and read
/// until the connection ends (the helper behind `foxglove_client`).
fn client(addr: &str) -> Result<()> {
    use tungstenite::client::IntoClientRequest;
    use tungstenite::Message;
    let mut request = format!("ws://{addr}").into_client_request()?;
    request.headers_mut().insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse()?);
    let mut socket = None;
    for _ in 0..200 {
        if let Ok((s, _)) = tungstenite::connect(request.clone()) {
            socket = Some(s);
            break;
        }
        std::thread::sleep(Duration::from_millis(25));
    }
    let Some(mut socket) = socket else { bail!("no Foxglove server on {addr}") };
    let mut next_id = 1;
    while let Ok(m) = socket.read() {
        if let Message::Text(t) = m {
            let v: serde_json::Value = serde_json::from_str(&t)?;
            if v["op"] == "advertise" {
                let subs: Vec<_> = v["channels"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|c| {
                        next_id += 1;
                        serde_json::json!({ "id": next_id, "channelId": c["id"] })
                    })
                    .collect();
                socket.send(Message::Text(
                    serde_json::json!({ "op": "subscribe", "subscriptions": subs }).to_string().into(),
                ))?;
            }
        }
    }
    Ok(())
}
