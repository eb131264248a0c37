//! How a balbot process reaches Zenoh: the endpoint it listens on or
//! connects to, and the user's Zenoh configuration file (credentials,
//! access control, TLS), checked before a session opens so that a bad one
//! is named, not discovered later.

use std::path::Path;
use zenoh::Config;

/// Where the bridge listens unless told otherwise: this machine only.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";
/// How long a client waits to reach its endpoint [ms].
pub const CLIENT_CONNECT_TIMEOUT_MS: u64 = 5_000;

/// Why a link cannot be set up. Every one is a set-up error (exit 2).
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The Zenoh configuration file cannot be read or parsed.
    #[error("Zenoh configuration {file}: {reason}")]
    Config {
        /// The file.
        file: String,
        /// Why.
        reason: String,
    },
    /// The endpoint is not `tcp/HOST:PORT` or `tls/HOST:PORT`.
    #[error("malformed Zenoh endpoint `{endpoint}`: {reason} (expected tcp/HOST:PORT or tls/HOST:PORT, e.g. {DEFAULT_LISTEN})")]
    Endpoint {
        /// The endpoint as given.
        endpoint: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Commanding was asked for without authenticated clients.
    #[error("--allow-commands: {0}")]
    Unauthenticated(String),
    /// Zenoh could not open the session (a port in use, nothing listening).
    #[error("Zenoh session {action} {endpoint}: {reason}")]
    Open {
        /// "listening on" or "connecting to".
        action: &'static str,
        /// The endpoint.
        endpoint: String,
        /// Zenoh's error.
        reason: String,
    },
}

/// Listen for peers, or connect to one (a router, another bridge).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Endpoint {
    Listen(String),
    Connect(String),
}

impl Endpoint {
    /// The endpoint's text.
    pub fn text(&self) -> &str {
        match self {
            Endpoint::Listen(e) | Endpoint::Connect(e) => e,
        }
    }

    fn action(&self) -> &'static str {
        match self {
            Endpoint::Listen(_) => "listening on",
            Endpoint::Connect(_) => "connecting to",
        }
    }
}

/// Check an endpoint: `tcp` or `tls`, a host and a port (Zenoh's own
/// parser accepts much more and fails later, less clearly).
pub fn check_endpoint(endpoint: &str) -> Result<(), LinkError> {
    let bad = |reason: &str| LinkError::Endpoint { endpoint: endpoint.to_string(), reason: reason.to_string() };
    let (proto, address) = endpoint.split_once('/').ok_or_else(|| bad("no protocol"))?;
    if !matches!(proto, "tcp" | "tls") {
        return Err(bad(&format!("protocol `{proto}` is not one this build has")));
    }
    let address = address.split(['?', '#']).next().unwrap_or(address);
    let (host, port) = address.rsplit_once(':').ok_or_else(|| bad("no port"))?;
    let host = host.strip_prefix('[').and_then(|h| h.strip_suffix(']')).unwrap_or(host);
    if host.is_empty() || host.contains(['/', ' ']) {
        return Err(bad("no host"));
    }
    port.parse::<u16>().map_err(|_| bad(&format!("port `{port}` is not a number from 0 to 65535")))?;
    Ok(())
}

/// The role a session plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The bridge: a peer, listening (or connecting to a router).
    Bridge,
    /// A remote tool: a client of one endpoint.
    Client,
}

/// The session's configuration: the user's file (or Zenoh's defaults with
/// multicast scouting off), then the role and the endpoint over it.
pub fn config(file: Option<&Path>, role: Role, endpoint: &Endpoint) -> Result<Config, LinkError> {
    check_endpoint(endpoint.text())?;
    let mut config = match file {
        Some(path) => read(path)?,
        None => {
            let mut c = Config::default();
            set(&mut c, "scouting/multicast/enabled", "false", None)?;
            c
        }
    };
    let origin = file.map(Path::to_path_buf);
    let o = origin.as_deref();
    let list = format!("[{}]", serde_json::Value::from(endpoint.text()));
    match (role, endpoint) {
        (Role::Bridge, Endpoint::Listen(_)) => {
            set(&mut config, "mode", "\"peer\"", o)?;
            set(&mut config, "listen/endpoints", &list, o)?;
            // A port in use is an error now, not a retry forever.
            set(&mut config, "listen/timeout_ms", "0", o)?;
            set(&mut config, "listen/exit_on_failure", "true", o)?;
        }
        (Role::Bridge, Endpoint::Connect(_)) => {
            set(&mut config, "mode", "\"peer\"", o)?;
            set(&mut config, "connect/endpoints", &list, o)?;
            // The bridge comes up before its router and waits for it.
            set(&mut config, "connect/timeout_ms", "-1", o)?;
            set(&mut config, "connect/exit_on_failure", "false", o)?;
            // A peer listens on every interface by default: this one
            // listens nowhere (its router takes the clients).
            set(&mut config, "listen/endpoints", "[]", o)?;
        }
        (Role::Client, _) => {
            set(&mut config, "mode", "\"client\"", o)?;
            set(&mut config, "connect/endpoints", &list, o)?;
            set(&mut config, "connect/timeout_ms", &CLIENT_CONNECT_TIMEOUT_MS.to_string(), o)?;
            set(&mut config, "connect/exit_on_failure", "true", o)?;
            set(&mut config, "listen/endpoints", "[]", o)?;
        }
    }
    Ok(config)
}

fn read(path: &Path) -> Result<Config, LinkError> {
    let file = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|e| LinkError::Config { file: file.clone(), reason: e.to_string() })?;
    // Zenoh picks the syntax by the extension; say which when it is none of them.
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let parsed = match ext {
        "json5" | "json" => Config::from_json5(&text),
        "yaml" | "yml" => Config::from_file(path),
        _ => {
            return Err(LinkError::Config {
                file,
                reason: format!("unknown extension `{ext}`: name it .json5, .json or .yaml"),
            })
        }
    };
    let mut config = parsed.map_err(|e| LinkError::Config { file: file.clone(), reason: e.to_string() })?;
    relative_to_file(&mut config, path)?;
    Ok(config)
}

/// The file-valued settings a relative path may be given for.
const PATH_KEYS: [&str; 6] = [
    "transport/auth/usrpwd/dictionary_file",
    "transport/link/tls/root_ca_certificate",
    "transport/link/tls/listen_private_key",
    "transport/link/tls/listen_certificate",
    "transport/link/tls/connect_private_key",
    "transport/link/tls/connect_certificate",
];

/// Relative paths in a configuration file are relative to the file (Zenoh
/// takes them from the working directory, which a service does not choose).
fn relative_to_file(config: &mut Config, path: &Path) -> Result<(), LinkError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    for key in PATH_KEYS {
        let Ok(serde_json::Value::String(value)) = serde_json::from_str::<serde_json::Value>(&get(config, key)) else {
            continue;
        };
        if Path::new(&value).is_relative() {
            let full = dir.join(&value);
            if !full.is_file() {
                return Err(LinkError::Config {
                    file: path.display().to_string(),
                    reason: format!("{key}: no file {}", full.display()),
                });
            }
            set(config, key, &serde_json::Value::from(full.display().to_string()).to_string(), Some(path))?;
        }
    }
    Ok(())
}

fn set(config: &mut Config, key: &str, value: &str, origin: Option<&Path>) -> Result<(), LinkError> {
    config.insert_json5(key, value).map_err(|e| LinkError::Config {
        file: origin.map_or("(Zenoh's defaults)".to_string(), |p| p.display().to_string()),
        reason: format!("setting {key} = {value}: {e}"),
    })
}

/// A setting's value as JSON (`null` when unset).
pub fn get(config: &Config, key: &str) -> String {
    config.get_json(key).unwrap_or_else(|_| "null".to_string())
}

/// Commanding needs authenticated clients and access control: user and
/// password (or mutual TLS) and `access_control.enabled`, from the file.
pub fn check_commanding(config: &Config, file: Option<&Path>, endpoint: &Endpoint) -> Result<(), LinkError> {
    let Some(file) = file else {
        return Err(LinkError::Unauthenticated(
            "commanding a robot needs --zenoh-config with authentication and access control \
             (see deploy/zenoh/bridge.json5)"
                .to_string(),
        ));
    };
    let name = file.display();
    let usrpwd = get(config, "transport/auth/usrpwd/dictionary_file") != "null";
    let mtls = get(config, "transport/link/tls/enable_mtls") == "true";
    let user = get(config, "transport/auth/usrpwd/user") != "null";
    match endpoint {
        Endpoint::Listen(e) => {
            // TLS settings bind tls/ links only: mTLS authenticates no tcp/ client.
            let mtls = mtls && e.starts_with("tls/");
            if !usrpwd && !mtls {
                return Err(LinkError::Unauthenticated(format!(
                    "{name} authenticates no client on {e}: set transport.auth.usrpwd.dictionary_file, or \
                     transport.link.tls.enable_mtls with a tls/ endpoint"
                )));
            }
            if get(config, "access_control/enabled") != "true" {
                return Err(LinkError::Unauthenticated(format!(
                    "{name} has access_control.enabled false: every authenticated client could command"
                )));
            }
            if get(config, "access_control/default_permission") != "\"deny\"" {
                return Err(LinkError::Unauthenticated(format!(
                    "{name} has access_control.default_permission not \"deny\": a user no rule names could command"
                )));
            }
        }
        // Its router authenticates the clients and holds the access control.
        Endpoint::Connect(_) => {
            if !user && !mtls {
                return Err(LinkError::Unauthenticated(format!(
                    "{name} does not authenticate this bridge to its router: set transport.auth.usrpwd.user \
                     and password, or TLS client certificates"
                )));
            }
        }
    }
    Ok(())
}

/// Open a session; Zenoh's error, with the endpoint, when it cannot.
pub fn open(config: Config, endpoint: &Endpoint) -> Result<zenoh::Session, LinkError> {
    use zenoh::Wait;
    zenoh::open(config).wait().map_err(|e| {
        let mut reason = reason(&e);
        if matches!(endpoint, Endpoint::Connect(_)) && reason.contains("Timeout") {
            reason = format!(
                "no Zenoh peer there accepted this client within {} s: nothing listens there, or it wants \
                 credentials this client did not give (--zenoh-config) ({reason})",
                CLIENT_CONNECT_TIMEOUT_MS / 1000
            );
        }
        LinkError::Open { action: endpoint.action(), endpoint: endpoint.text().to_string(), reason }
    })
}

/// Zenoh's error without the source locations it appends (` at …/x.rs:61.`).
pub fn reason(e: &dyn std::fmt::Display) -> String {
    let text = e.to_string();
    let mut out = String::with_capacity(text.len());
    let mut rest = text.as_str();
    while let Some(i) = rest.find(" at ") {
        let after = &rest[i + 4..];
        let end = after.find(|c: char| c.is_whitespace() || c == ']').unwrap_or(after.len());
        let token = after[..end].trim_end_matches('.');
        let is_location = token.rsplit_once(".rs:").is_some_and(|(_, line)| line.chars().all(|c| c.is_ascii_digit()));
        out.push_str(&rest[..i]);
        if !is_location {
            out.push_str(" at ");
            out.push_str(&after[..end]);
        }
        rest = &after[end..];
    }
    out.push_str(rest);
    out.trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked_and_named() {
        for ok in ["tcp/127.0.0.1:7447", "tls/localhost:7448", "tcp/[::1]:7447", "tcp/10.0.0.2:0"] {
            assert!(check_endpoint(ok).is_ok(), "{ok}");
        }
        for (bad, why) in [
            ("127.0.0.1:7447", "no protocol"),
            ("udp/127.0.0.1:7447", "protocol `udp`"),
            ("tcp/127.0.0.1", "no port"),
            ("tcp/:7447", "no host"),
            ("tcp/127.0.0.1:99999", "port `99999`"),
        ] {
            let e = check_endpoint(bad).unwrap_err().to_string();
            assert!(e.contains(bad) && e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn zenoh_source_locations_are_cut_from_its_errors() {
        let e =
            "Can not create a new TCP listener bound to tcp/127.0.0.1:7447: [127.0.0.1:7447: Address already in use \
                 (os error 98) at /root/.cargo/registry/src/x/zenoh-link-commons-1.10.2/src/tcp.rs:61.] at \
                 /root/.cargo/registry/src/x/zenoh-link-tcp-1.10.2/src/unicast.rs:338.";
        assert_eq!(
            reason(&e),
            "Can not create a new TCP listener bound to tcp/127.0.0.1:7447: [127.0.0.1:7447: Address already in use \
             (os error 98)]"
        );
        assert_eq!(reason(&"look at the sky"), "look at the sky");
    }

    #[test]
    fn the_defaults_listen_where_told_and_scout_no_network() {
        let connecting = config(None, Role::Bridge, &Endpoint::Connect(DEFAULT_LISTEN.into())).unwrap();
        assert_eq!(get(&connecting, "listen/endpoints"), "[]", "a connecting bridge listens nowhere");
        let c = config(None, Role::Bridge, &Endpoint::Listen(DEFAULT_LISTEN.into())).unwrap();
        assert_eq!(get(&c, "listen/endpoints"), format!("[\"{DEFAULT_LISTEN}\"]"));
        assert_eq!(get(&c, "scouting/multicast/enabled"), "false");
        assert_eq!(get(&c, "mode"), "\"peer\"");
    }

    #[test]
    fn an_unreadable_or_malformed_file_is_named() {
        let dir = std::env::temp_dir().join(format!("balbot-link-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let missing = dir.join("missing.json5");
        let e = config(Some(&missing), Role::Bridge, &Endpoint::Listen(DEFAULT_LISTEN.into())).unwrap_err();
        assert!(e.to_string().contains("missing.json5"), "{e}");
        let bad = dir.join("bad.json5");
        std::fs::write(&bad, "{ mode: \"peer\", transport: { auth: 3 }, }").unwrap();
        let e = config(Some(&bad), Role::Bridge, &Endpoint::Listen(DEFAULT_LISTEN.into())).unwrap_err();
        assert!(e.to_string().contains("bad.json5"), "{e}");
        let txt = dir.join("zenoh.txt");
        std::fs::write(&txt, "{}").unwrap();
        let e = config(Some(&txt), Role::Bridge, &Endpoint::Listen(DEFAULT_LISTEN.into())).unwrap_err();
        assert!(e.to_string().contains("unknown extension"), "{e}");
    }

    #[test]
    fn the_deployed_bridge_configuration_reads_and_allows_commanding() {
        let file = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../deploy/zenoh/bridge.json5"));
        let listen = Endpoint::Listen(DEFAULT_LISTEN.into());
        let c = config(Some(file), Role::Bridge, &listen).unwrap();
        check_commanding(&c, Some(file), &listen).unwrap();
        let dictionary = get(&c, "transport/auth/usrpwd/dictionary_file");
        assert!(dictionary.ends_with("deploy/zenoh/users.txt\""), "resolved beside the file: {dictionary}");
        for client in ["operator.json5", "viewer.json5"] {
            let f = file.with_file_name(client);
            config(Some(&f), Role::Client, &Endpoint::Connect(DEFAULT_LISTEN.into())).unwrap();
        }
    }

    #[test]
    fn commanding_without_authentication_or_access_control_is_refused() {
        let listen = Endpoint::Listen(DEFAULT_LISTEN.into());
        let c = config(None, Role::Bridge, &listen).unwrap();
        assert!(check_commanding(&c, None, &listen).unwrap_err().to_string().contains("deploy/zenoh/bridge.json5"));
        let open = Path::new("open.json5");
        assert!(check_commanding(&c, Some(open), &listen).unwrap_err().to_string().contains("authenticates no client"));
        let mut mtls_on_tcp = c.clone();
        mtls_on_tcp.insert_json5("transport/link/tls/enable_mtls", "true").unwrap();
        mtls_on_tcp.insert_json5("access_control/enabled", "true").unwrap();
        let e = check_commanding(&mtls_on_tcp, Some(open), &listen).unwrap_err().to_string();
        assert!(e.contains("with a tls/ endpoint"), "mTLS on a tcp/ endpoint authenticates nobody: {e}");
        let tls = Endpoint::Listen("tls/127.0.0.1:7447".into());
        let mut allowing = mtls_on_tcp.clone();
        allowing.insert_json5("access_control/default_permission", "\"allow\"").unwrap();
        let e = check_commanding(&allowing, Some(open), &tls).unwrap_err().to_string();
        assert!(e.contains("default_permission"), "{e}");
        let mut denying = allowing;
        denying.insert_json5("access_control/default_permission", "\"deny\"").unwrap();
        check_commanding(&denying, Some(open), &tls).unwrap();
    }
}
