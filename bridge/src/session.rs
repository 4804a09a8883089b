//! The bridge's zenoh session: listens and connects only on the endpoints it is given
//! (loopback by default) and scouts by multicast only when asked; a zenoh configuration
//! file, when given, is the base (TLS, user/password and the rest pass through) and the
//! options replace its endpoints.

use std::path::PathBuf;

/// Where the default session listens: loopback, zenoh's usual port.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";

/// How to open the session.
#[derive(Debug, Clone, Default)]
pub struct SessionOptions {
    /// Endpoints to listen on (`tcp/127.0.0.1:7447`); empty: the file's, else
    /// [`DEFAULT_LISTEN`].
    pub listen: Vec<String>,
    /// Endpoints (routers, peers) to connect to.
    pub connect: Vec<String>,
    /// A zenoh configuration file (JSON5), the base of the session's configuration.
    pub config_file: Option<PathBuf>,
    /// Scout for peers by UDP multicast (off unless asked for).
    pub multicast_scouting: bool,
}

/// Errors opening the session; each says what to fix.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The configuration file could not be read or parsed.
    #[error("zenoh configuration {path}: {reason}")]
    ConfigFile {
        /// The file.
        path: PathBuf,
        /// zenoh's reason.
        reason: String,
    },
    /// An option zenoh refused (an endpoint it cannot parse).
    #[error("{option}: {reason}")]
    Option {
        /// The option (`--listen tcp/…`).
        option: String,
        /// zenoh's reason.
        reason: String,
    },
    /// zenoh could not open the session (the port is taken, a router is unreachable).
    #[error("cannot open the zenoh session: {0}")]
    Open(String),
}

fn json_list(values: &[String]) -> String {
    let quoted: Vec<String> = values
        .iter()
        .map(|v| format!("\"{}\"", v.escape_default()))
        .collect();
    format!("[{}]", quoted.join(","))
}

/// The session's zenoh configuration.
pub fn config(options: &SessionOptions) -> Result<zenoh::Config, SessionError> {
    let mut config = match &options.config_file {
        Some(path) => zenoh::Config::from_file(path).map_err(|e| SessionError::ConfigFile {
            path: path.clone(),
            reason: e.to_string(),
        })?,
        None => zenoh::Config::default(),
    };
    let mut set = |key: &str, value: String, option: String| {
        config
            .insert_json5(key, &value)
            .map_err(|e| SessionError::Option {
                option,
                reason: e.to_string(),
            })
    };
    let listen = if options.listen.is_empty() && options.config_file.is_none() {
        vec![DEFAULT_LISTEN.to_string()]
    } else {
        options.listen.clone()
    };
    if !listen.is_empty() {
        set(
            "listen/endpoints",
            json_list(&listen),
            format!("--listen {}", listen.join(" ")),
        )?;
    }
    if !options.connect.is_empty() {
        set(
            "connect/endpoints",
            json_list(&options.connect),
            format!("--connect {}", options.connect.join(" ")),
        )?;
    }
    set(
        "scouting/multicast/enabled",
        options.multicast_scouting.to_string(),
        "--multicast-scouting".into(),
    )?;
    Ok(config)
}

/// Opens the session.
pub fn open(options: &SessionOptions) -> Result<zenoh::Session, SessionError> {
    use zenoh::Wait;
    zenoh::open(config(options)?)
        .wait()
        .map_err(|e| SessionError::Open(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_session_listens_on_loopback_and_never_scouts_by_multicast() {
        let c = config(&SessionOptions::default()).unwrap();
        let text = format!("{c}");
        assert!(text.contains("tcp/127.0.0.1:7447"), "{text}");
        assert!(!text.contains("[::]"), "no wildcard listen: {text}");
        let multicast = c.get_json("scouting/multicast/enabled").unwrap();
        assert_eq!(multicast, "false");
    }

    #[test]
    fn a_bad_endpoint_names_the_option() {
        let options = SessionOptions {
            listen: vec!["nonsense".into()],
            ..SessionOptions::default()
        };
        let e = config(&options).unwrap_err().to_string();
        assert!(e.starts_with("--listen nonsense"), "{e}");
    }
}
