//! DDS Security from the SROS2 environment: which enclave of a keystore a node loads, or
//! why it must not start.
//!
//! The same variables and rules as ROS 2's rcl: security is on only with
//! `ROS_SECURITY_ENABLE=true`; the enclave is `ROS_SECURITY_ENCLAVE_OVERRIDE`, else the
//! node's `--enclave` flag, else (ratbot's default) the node's fully qualified name; its
//! files are in `$ROS_SECURITY_KEYSTORE/enclaves/<enclave>`. With
//! `ROS_SECURITY_STRATEGY=Enforce` a node whose enclave is missing a file refuses to start
//! and names the file; with any other strategy (rcl's `Permissive`) it warns and runs
//! without security. A build without the `security` feature refuses `Enforce` the same way.

use std::path::{Path, PathBuf};

use crate::error::{NodeError, Result};

/// `true` turns DDS Security on (exactly this text, as rcl reads it).
pub const ENV_ENABLE: &str = "ROS_SECURITY_ENABLE";
/// `Enforce`, or anything else for `Permissive`.
pub const ENV_STRATEGY: &str = "ROS_SECURITY_STRATEGY";
/// The keystore directory (the one with `enclaves/`).
pub const ENV_KEYSTORE: &str = "ROS_SECURITY_KEYSTORE";
/// An enclave path that overrides every node's own (`--enclave`, the default).
pub const ENV_ENCLAVE_OVERRIDE: &str = "ROS_SECURITY_ENCLAVE_OVERRIDE";

/// The files of an enclave, by their SROS2 names (what rustdds's
/// `with_ros_default_names` opens).
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// Whether this build can open secured participants (the `security` feature).
pub const BUILT_WITH_SECURITY: bool = cfg!(feature = "security");

/// What a missing enclave does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// Refuse to start.
    Enforce,
    /// Warn and run without security.
    Permissive,
}

/// The security settings of the environment (plus a node's `--enclave`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SecurityEnv {
    pub enable: bool,
    pub strategy: Strategy,
    pub keystore: Option<PathBuf>,
    pub enclave_override: Option<String>,
}

impl SecurityEnv {
    /// Reads `ROS_SECURITY_*`.
    pub fn from_env() -> Self {
        Self::from_lookup(|k| std::env::var(k).ok())
    }

    /// Reads the variables through `get` (tests pass a map).
    pub fn from_lookup(get: impl Fn(&str) -> Option<String>) -> Self {
        let set = |k: &str| get(k).filter(|v| !v.trim().is_empty());
        Self {
            enable: get(ENV_ENABLE).as_deref() == Some("true"),
            strategy: match get(ENV_STRATEGY).as_deref() {
                Some("Enforce") => Strategy::Enforce,
                _ => Strategy::Permissive,
            },
            keystore: set(ENV_KEYSTORE).map(PathBuf::from),
            enclave_override: set(ENV_ENCLAVE_OVERRIDE),
        }
    }

    /// The enclave directory a node named `fqn` (flag `--enclave` = `flag`) must open,
    /// `None` for no security, or the reason it must not start.
    pub fn enclave_dir(&self, flag: Option<&str>, fqn: &str) -> Result<Option<PathBuf>> {
        if !self.enable {
            return Ok(None);
        }
        let enforce = self.strategy == Strategy::Enforce;
        if !BUILT_WITH_SECURITY {
            if enforce {
                return Err(NodeError::Security(format!(
                    "{ENV_ENABLE}=true and {ENV_STRATEGY}=Enforce, but this build lacks DDS \
                     Security (ratbot-node's `security` feature, on by default, is off)"
                )));
            }
            tracing::warn!(
                "{ENV_ENABLE}=true but this build lacks DDS Security: running unsecured"
            );
            return Ok(None);
        }
        let enclave = self
            .enclave_override
            .as_deref()
            .or(flag)
            .unwrap_or(fqn)
            .to_string();
        let dir = match self.find(&enclave) {
            Ok(dir) => dir,
            Err(reason) if enforce => return Err(NodeError::Security(reason)),
            Err(reason) => {
                tracing::warn!("{reason}; running unsecured ({ENV_STRATEGY} is not Enforce)");
                return Ok(None);
            }
        };
        Ok(Some(dir))
    }

    /// The directory of `enclave` with every file it needs, or what is missing.
    fn find(&self, enclave: &str) -> std::result::Result<PathBuf, String> {
        let keystore = self
            .keystore
            .as_deref()
            .ok_or_else(|| format!("{ENV_ENABLE}=true but {ENV_KEYSTORE} is not set"))?;
        check_enclave_name(enclave)?;
        let dir = keystore
            .join("enclaves")
            .join(enclave.trim_start_matches('/'));
        if !dir.is_dir() {
            return Err(format!(
                "DDS Security enclave {enclave}: no directory {}",
                dir.display()
            ));
        }
        for f in ENCLAVE_FILES {
            let p = dir.join(f);
            if let Err(e) = std::fs::File::open(&p) {
                return Err(format!(
                    "DDS Security enclave {enclave}: cannot read {}: {e}",
                    p.display()
                ));
            }
        }
        Ok(dir)
    }
}

/// An enclave path: absolute, `/`-separated ROS names, no `..` (it becomes a directory).
fn check_enclave_name(enclave: &str) -> std::result::Result<(), String> {
    let ok = enclave.starts_with('/')
        && enclave.len() > 1
        && enclave[1..].split('/').all(|part| {
            !part.is_empty() && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        });
    if ok {
        Ok(())
    } else {
        Err(format!(
            "DDS Security enclave {enclave:?} is not an absolute path of ROS names (like /ratbot/gait)"
        ))
    }
}

/// Checks every file of an enclave the way the plugins will use it, so a bad one is
/// refused by name (rustdds's own errors do not say which file): the certificates
/// parse, `cert.pem` is signed by the identity CA and matches `key.pem`, and both
/// documents verify against the permissions CA.
#[cfg(feature = "security")]
pub fn check_enclave_files(dir: &Path) -> std::result::Result<(), String> {
    use openssl::{
        pkcs7::{Pkcs7, Pkcs7Flags},
        pkey::PKey,
        stack::Stack,
        x509::{X509, store::X509StoreBuilder},
    };
    let read = |f: &str| {
        let p = dir.join(f);
        std::fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
    };
    let bad = |f: &str, why: String| format!("{}: {why}", dir.join(f).display());
    let cert = |f: &str| {
        X509::from_pem(&read(f)?).map_err(|e| bad(f, format!("not a PEM certificate ({e})")))
    };
    let identity_ca = cert("identity_ca.cert.pem")?;
    let own = cert("cert.pem")?;
    let ca_key = identity_ca
        .public_key()
        .map_err(|e| bad("identity_ca.cert.pem", e.to_string()))?;
    if !own.verify(&ca_key).unwrap_or(false) {
        return Err(bad("cert.pem", "not signed by identity_ca.cert.pem".into()));
    }
    let key = PKey::private_key_from_pem(&read("key.pem")?)
        .map_err(|e| bad("key.pem", format!("not a PEM private key ({e})")))?;
    let own_pub = own
        .public_key()
        .map_err(|e| bad("cert.pem", e.to_string()))?;
    if !own_pub.public_eq(&key) {
        return Err(bad("key.pem", "is not the key of cert.pem".into()));
    }
    let permissions_ca = cert("permissions_ca.cert.pem")?;
    let store = {
        let mut b = X509StoreBuilder::new().map_err(|e| e.to_string())?;
        b.add_cert(permissions_ca).map_err(|e| e.to_string())?;
        b.build()
    };
    let no_certs = Stack::new().map_err(|e| e.to_string())?;
    for f in ["governance.p7s", "permissions.p7s"] {
        let (p7, content) = Pkcs7::from_smime(&read(f)?)
            .map_err(|e| bad(f, format!("not an S/MIME signed document ({e})")))?;
        p7.verify(
            &no_certs,
            &store,
            content.as_deref(),
            None,
            Pkcs7Flags::empty(),
        )
        .map_err(|e| {
            bad(
                f,
                format!("does not verify against permissions_ca.cert.pem ({e})"),
            )
        })?;
    }
    Ok(())
}

/// Adds the enclave's files to the participant builder (rustdds's built-in plugins:
/// PKI-DH authentication, the permissions/governance access control, AES-GCM-GMAC),
/// after [`check_enclave_files`].
#[cfg(feature = "security")]
pub(crate) fn secure(
    builder: rustdds::DomainParticipantBuilder,
    enclave_dir: &Path,
) -> Result<rustdds::DomainParticipantBuilder> {
    check_enclave_files(enclave_dir)
        .map_err(|e| NodeError::Security(format!("DDS Security enclave: {e}")))?;
    // rustdds reads key.pem unencrypted (SROS2 writes it so); the password is unused.
    Ok(builder.builtin_security(
        rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(
            enclave_dir,
            String::new(),
        ),
    ))
}

/// Without the feature no participant can be secured.
#[cfg(not(feature = "security"))]
pub(crate) fn secure(
    _builder: rustdds::DomainParticipantBuilder,
    enclave_dir: &Path,
) -> Result<rustdds::DomainParticipantBuilder> {
    Err(NodeError::Security(format!(
        "enclave {} asked for, but this build lacks DDS Security (ratbot-node's `security` feature, on by default, is off)",
        enclave_dir.display()
    )))
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use super::*;

    fn env(pairs: &[(&str, &str)]) -> SecurityEnv {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        SecurityEnv::from_lookup(|k| m.get(k).cloned())
    }

    /// A keystore with enclaves /ratbot/gait and /ratbot/spine (by the project's tool),
    /// spine without its permissions.p7s, and /ratbot/mock with a foreign cert.pem.
    fn keystore(root: &Path) {
        let tool =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../launch-scripts/make-keystore.sh");
        let make = |ks: &Path, enclaves: &[&str]| {
            let mut c = std::process::Command::new(&tool);
            for e in enclaves {
                c.args(["--enclave", e]);
            }
            let out = c.arg(ks).output().expect("run make-keystore.sh");
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
        };
        make(root, &["/ratbot/gait", "/ratbot/spine", "/ratbot/mock"]);
        std::fs::remove_file(root.join("enclaves/ratbot/spine/permissions.p7s")).unwrap();
        let other = root.join("other");
        make(&other, &["/ratbot/mock"]);
        std::fs::copy(
            other.join("enclaves/ratbot/mock/cert.pem"),
            root.join("enclaves/ratbot/mock/cert.pem"),
        )
        .unwrap();
    }

    #[test]
    fn off_unless_enable_is_true() {
        for v in ["", "1", "TRUE", "false"] {
            let e = env(&[(ENV_ENABLE, v), (ENV_STRATEGY, "Enforce")]);
            assert_eq!(e.enclave_dir(None, "/n").ok(), Some(None), "{v:?}");
        }
    }

    #[test]
    fn enforce_refuses_naming_what_is_missing() {
        let root = std::env::temp_dir().join(format!("ratbot-sec-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        if BUILT_WITH_SECURITY {
            keystore(&root);
        }
        let ks = root.to_string_lossy().to_string();
        let on = |extra: &[(&'static str, &str)]| {
            let mut v = vec![
                (ENV_ENABLE, "true"),
                (ENV_STRATEGY, "Enforce"),
                (ENV_KEYSTORE, ks.as_str()),
            ];
            v.extend_from_slice(extra);
            env(&v)
        };
        let err = |r: Result<Option<PathBuf>>| r.expect_err("must refuse").to_string();
        if !BUILT_WITH_SECURITY {
            assert!(err(on(&[]).enclave_dir(None, "/ratbot/gait")).contains("lacks DDS Security"));
            let _ = std::fs::remove_dir_all(&root);
            return;
        }
        let gait = root.join("enclaves/ratbot/gait");
        // The default is the node's name; the flag beats it; the override beats both.
        assert_eq!(
            on(&[]).enclave_dir(None, "/ratbot/gait").unwrap(),
            Some(gait.clone())
        );
        assert_eq!(
            on(&[]).enclave_dir(Some("/ratbot/gait"), "/x").unwrap(),
            Some(gait.clone())
        );
        assert_eq!(
            on(&[(ENV_ENCLAVE_OVERRIDE, "/ratbot/gait")])
                .enclave_dir(Some("/y"), "/x")
                .unwrap(),
            Some(gait)
        );
        let m = err(on(&[]).enclave_dir(None, "/ratbot/spine"));
        assert!(m.contains("permissions.p7s"), "{m}");
        #[cfg(feature = "security")]
        {
            let m =
                check_enclave_files(&root.join("enclaves/ratbot/mock")).expect_err("foreign cert");
            assert!(
                m.contains("cert.pem: not signed by identity_ca.cert.pem"),
                "{m}"
            );
            assert_eq!(
                check_enclave_files(&root.join("enclaves/ratbot/gait")),
                Ok(())
            );
        }
        let m = err(on(&[]).enclave_dir(None, "/ratbot/nobody"));
        assert!(m.contains("ratbot/nobody"), "{m}");
        let m = err(on(&[]).enclave_dir(Some("/../etc"), "/x"));
        assert!(m.contains("not an absolute path"), "{m}");
        let m = err(env(&[(ENV_ENABLE, "true"), (ENV_STRATEGY, "Enforce")])
            .enclave_dir(None, "/ratbot/gait"));
        assert!(m.contains(ENV_KEYSTORE), "{m}");
        // Permissive: the same gaps run unsecured.
        let permissive = env(&[(ENV_ENABLE, "true"), (ENV_KEYSTORE, ks.as_str())]);
        assert_eq!(
            permissive.enclave_dir(None, "/ratbot/spine").ok(),
            Some(None)
        );
        let _ = std::fs::remove_dir_all(&root);
    }
}
