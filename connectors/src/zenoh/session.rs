//! Zenoh sessions: one per host table, shared by every connector of a process that names the
//! same settings.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::OpError;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, OnceLock, Weak};

/// Session settings of a host (`[hosts.NAME]`) or of an explicit connector (`session = {...}`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionConfig {
    /// "peer" (default), "client" (needs a router or peer to `connect` to) or "router".
    #[serde(default = "default_mode")]
    pub mode: String,
    /// Endpoints to listen on, such as "tcp/0.0.0.0:7447". Default: none.
    #[serde(default)]
    pub listen: Vec<String>,
    /// Endpoints to connect to, such as "tcp/192.168.1.10:7447"; retried until the peer is
    /// up. Default: none.
    #[serde(default)]
    pub connect: Vec<String>,
    /// Find peers by UDP multicast on the local network. Default false: only the endpoints.
    #[serde(default)]
    pub multicast_scouting: bool,
    /// A zenoh configuration file (JSON5), relative to the graph file, for TLS, user/password
    /// authentication and any other zenoh setting; the keys above are applied on top of it.
    #[serde(default)]
    pub config: Option<String>,
}

impl Default for SessionConfig {
    fn default() -> Self {
        SessionConfig {
            mode: default_mode(),
            listen: Vec::new(),
            connect: Vec::new(),
            multicast_scouting: false,
            config: None,
        }
    }
}

fn default_mode() -> String {
    "peer".into()
}

impl SessionConfig {
    /// Checks what can be checked before opening.
    pub fn check(&self) -> Result<(), sonarflow_runtime::ConfigError> {
        use sonarflow_runtime::ConfigError;
        if !["peer", "client", "router"].contains(&self.mode.as_str()) {
            return Err(ConfigError::key(
                "session.mode",
                format!(
                    "is \"peer\", \"client\" or \"router\", not \"{}\"",
                    self.mode
                ),
            ));
        }
        if self.mode == "client" && self.connect.is_empty() && self.config.is_none() {
            return Err(ConfigError::key(
                "session.mode",
                "a \"client\" session needs `session.connect` endpoints",
            ));
        }
        Ok(())
    }

    /// The zenoh configuration; `config_path` is `config` resolved against the graph file.
    pub fn zenoh_config(&self, config_path: Option<&PathBuf>) -> Result<::zenoh::Config, String> {
        let mut cfg = match config_path {
            Some(p) => ::zenoh::Config::from_file(p)
                .map_err(|e| format!("zenoh config `{}`: {e}", p.display()))?,
            None => ::zenoh::Config::default(),
        };
        let set = |cfg: &mut ::zenoh::Config, key: &str, value: String| {
            cfg.insert_json5(key, &value)
                .map_err(|e| format!("zenoh setting `{key}` = {value}: {e}"))
        };
        if config_path.is_none() || self.mode != "peer" {
            set(&mut cfg, "mode", json(&self.mode))?;
        }
        // Without a file, listen exactly where asked (possibly nowhere, for a peer that only
        // connects) rather than on zenoh's default of every interface.
        if config_path.is_none() || !self.listen.is_empty() {
            set(&mut cfg, "listen/endpoints", json(&self.listen))?;
        }
        if !self.connect.is_empty() {
            set(&mut cfg, "connect/endpoints", json(&self.connect))?;
        }
        set(
            &mut cfg,
            "scouting/multicast/enabled",
            json(&self.multicast_scouting),
        )?;
        Ok(cfg)
    }
}

fn json<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_default()
}

type Sessions = tokio::sync::Mutex<HashMap<String, Weak<::zenoh::Session>>>;

fn sessions() -> &'static Sessions {
    static S: OnceLock<Sessions> = OnceLock::new();
    S.get_or_init(Default::default)
}

/// The process's session for these settings, opened on first use. Connectors of one host
/// share it: one listening socket, one set of links.
pub async fn shared(
    cfg: &SessionConfig,
    config_path: Option<&PathBuf>,
) -> Result<Arc<::zenoh::Session>, OpError> {
    let key = format!("{}|{:?}", json(cfg), config_path);
    let mut map = sessions().lock().await;
    if let Some(s) = map.get(&key).and_then(Weak::upgrade) {
        return Ok(s);
    }
    let zcfg = cfg.zenoh_config(config_path).map_err(OpError::new)?;
    let session = ::zenoh::open(zcfg).await.map_err(|e| {
        OpError::new(format!(
            "cannot open the zenoh session (listen {:?}, connect {:?}): {e}",
            cfg.listen, cfg.connect
        ))
    })?;
    let s = Arc::new(session);
    map.insert(key, Arc::downgrade(&s));
    Ok(s)
}
