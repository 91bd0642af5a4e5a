//! `launch-scripts/make-keystore.sh`: the keystore it makes has the SROS2 layout, its
//! certificates verify against the identity CA and its signed documents against the
//! permissions CA, each role is denied the topics it must not publish or read, and adding an
//! enclave later keeps the CA. No DDS participant: runs anywhere openssl does.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch-scripts/make-keystore.sh")
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ratbot-ks-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn have_openssl() -> bool {
    let ok = Command::new("openssl")
        .arg("version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        eprintln!("SKIPPED: openssl is not installed");
    }
    ok
}

fn run(cmd: &mut Command) -> Output {
    cmd.output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"))
}

fn make(ks: &Path, args: &[&str]) -> Output {
    run(Command::new(script()).args(args).arg(ks))
}

fn openssl_ok(args: &[&str]) -> bool {
    run(Command::new("openssl").args(args)).status.success()
}

/// `openssl smime -verify` of a signed document against a CA certificate.
fn smime_verifies(p7s: &Path, ca: &Path) -> bool {
    openssl_ok(&[
        "smime",
        "-verify",
        "-text",
        "-in",
        &p7s.to_string_lossy(),
        "-CAfile",
        &ca.to_string_lossy(),
        "-out",
        "/dev/null",
    ])
}

fn cert_verifies(cert: &Path, ca: &Path) -> bool {
    openssl_ok(&[
        "verify",
        "-CAfile",
        &ca.to_string_lossy(),
        &cert.to_string_lossy(),
    ])
}

fn subject(cert: &Path) -> String {
    let out = run(Command::new("openssl").args([
        "x509",
        "-noout",
        "-subject",
        "-nameopt",
        "RFC2253",
        "-in",
        &cert.to_string_lossy(),
    ]));
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

const FILES: [&str; 6] = [
    "cert.pem",
    "key.pem",
    "identity_ca.cert.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// The topics of `action` (`publish`, `subscribe`) inside the `<deny_rule>` of an
/// enclave's permissions.xml.
fn denied_to(ks: &Path, enclave: &str, action: &str) -> Vec<String> {
    let xml = std::fs::read_to_string(ks.join("enclaves").join(enclave).join("permissions.xml"))
        .expect("permissions.xml");
    let deny = xml
        .split("<deny_rule>")
        .nth(1)
        .and_then(|s| s.split("</deny_rule>").next())
        .unwrap_or("");
    let block = deny
        .split(&format!("<{action}>"))
        .nth(1)
        .and_then(|s| s.split(&format!("</{action}>")).next())
        .unwrap_or("");
    block
        .split("<topic>")
        .skip(1)
        .filter_map(|s| s.split("</topic>").next())
        .map(str::to_string)
        .collect()
}

fn denied(ks: &Path, enclave: &str) -> Vec<String> {
    denied_to(ks, enclave, "publish")
}

#[test]
fn default_keystore_verifies_and_denies_commands_by_role() {
    if !have_openssl() {
        return;
    }
    let ks = temp("default");
    let out = make(&ks, &[]);
    assert!(
        out.status.success(),
        "make-keystore.sh failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "public/ca.cert.pem",
        "public/identity_ca.cert.pem",
        "public/permissions_ca.cert.pem",
        "private/ca.key.pem",
        "private/identity_ca.key.pem",
        "private/permissions_ca.key.pem",
        "enclaves/governance.xml",
        "enclaves/governance.p7s",
    ] {
        assert!(ks.join(f).is_file(), "{f} missing");
    }
    let ca = ks.join("public/permissions_ca.cert.pem");
    assert!(smime_verifies(&ks.join("enclaves/governance.p7s"), &ca));
    let gov = std::fs::read_to_string(ks.join("enclaves/governance.xml")).expect("governance");
    assert!(gov.contains("<allow_unauthenticated_participants>false<"));
    assert!(gov.contains("<data_protection_kind>ENCRYPT<"));

    // Named after the nodes: a node's default enclave is its fully qualified name.
    let enclaves = [
        "ratbot_gait",
        "ratbot_spine",
        "ratbot_mock",
        "ratbot_servo_bridge",
        "ratbot_imu",
        "ratbot_ctl",
        "ratbot_record",
        "ratbot_viz",
    ];
    for e in enclaves {
        let dir = ks.join("enclaves").join(e);
        for f in FILES {
            assert!(dir.join(f).is_file(), "{e}/{f} missing");
        }
        // Through the enclave's own copies (symlinks), as a node reads them.
        assert!(
            cert_verifies(&dir.join("cert.pem"), &dir.join("identity_ca.cert.pem")),
            "{e}: cert.pem does not verify"
        );
        assert!(
            smime_verifies(
                &dir.join("permissions.p7s"),
                &dir.join("permissions_ca.cert.pem")
            ),
            "{e}: permissions.p7s does not verify"
        );
        assert!(smime_verifies(
            &dir.join("governance.p7s"),
            &dir.join("permissions_ca.cert.pem")
        ));
        assert_eq!(subject(&dir.join("cert.pem")), format!("subject=CN=/{e}"));
        let xml = std::fs::read_to_string(dir.join("permissions.xml")).expect("xml");
        assert!(xml.contains(&format!("<subject_name>CN=/{e}</subject_name>")));
        let mode = std::os::unix::fs::PermissionsExt::mode(
            &std::fs::metadata(dir.join("key.pem"))
                .expect("key")
                .permissions(),
        );
        assert_eq!(mode & 0o077, 0, "{e}/key.pem is readable by others");
    }
    let cmd = ["rt/gait/command", "rt/estop"];
    let all = ["rt/gait/command", "rt/estop", "rt/joint_commands"];
    let servo = ["rt/joint_commands"];
    let none: [&str; 0] = [];
    // The laptop's enclaves neither send nor receive the servo commands.
    for e in ["ratbot_ctl", "ratbot_record"] {
        assert_eq!(denied(&ks, e), servo, "{e}");
        assert_eq!(denied_to(&ks, e, "subscribe"), servo, "{e}");
    }
    assert_eq!(denied(&ks, "ratbot_viz"), all);
    assert_eq!(denied_to(&ks, "ratbot_viz", "subscribe"), servo);
    for e in ["ratbot_gait", "ratbot_spine"] {
        assert_eq!(denied(&ks, e), cmd, "{e}");
        assert_eq!(denied_to(&ks, e, "subscribe"), none, "{e}");
    }
    // The mock and the bridge read /joint_commands.
    for e in ["ratbot_mock", "ratbot_servo_bridge", "ratbot_imu"] {
        assert_eq!(denied(&ks, e), all, "{e}");
        assert_eq!(denied_to(&ks, e, "subscribe"), none, "{e}");
    }

    // A changed document no longer verifies: the checks above can fail.
    let p7s = ks.join("enclaves/ratbot_mock/permissions.p7s");
    let text = std::fs::read_to_string(&p7s).expect("p7s");
    let forged = ks.join("forged.p7s");
    std::fs::write(
        &forged,
        text.replacen("<topic>rt/joint_commands</topic>", "<topic>rt/x</topic>", 1),
    )
    .expect("write");
    assert!(!smime_verifies(&forged, &ca));
    // Nor does a certificate of another CA.
    let other = temp("other");
    assert!(
        make(&other, &["--enclave", "/ratbot/gait:controller"])
            .status
            .success()
    );
    assert!(!cert_verifies(
        &other.join("enclaves/ratbot/gait/cert.pem"),
        &ca
    ));
    let _ = std::fs::remove_dir_all(&ks);
    let _ = std::fs::remove_dir_all(&other);
}

#[test]
fn an_enclave_added_later_keeps_the_ca() {
    if !have_openssl() {
        return;
    }
    let ks = temp("add");
    assert!(
        make(
            &ks,
            &["--enclave", "/ratbot/ctl:operator", "--domains", "7"]
        )
        .status
        .success()
    );
    let ca_before = std::fs::read(ks.join("public/ca.cert.pem")).expect("ca");
    let out = make(&ks, &["--enclave", "/lab/viewer"]);
    assert!(out.status.success());
    assert_eq!(
        std::fs::read(ks.join("public/ca.cert.pem")).expect("ca"),
        ca_before
    );
    let dir = ks.join("enclaves/lab/viewer");
    assert!(cert_verifies(
        &dir.join("cert.pem"),
        &ks.join("public/identity_ca.cert.pem")
    ));
    assert!(cert_verifies(
        &ks.join("enclaves/ratbot/ctl/cert.pem"),
        &dir.join("identity_ca.cert.pem")
    ));
    // The default role is the one without commands (the viewer).
    assert_eq!(
        denied(&ks, "lab/viewer"),
        ["rt/gait/command", "rt/estop", "rt/joint_commands"]
    );
    assert_eq!(
        denied_to(&ks, "lab/viewer", "subscribe"),
        ["rt/joint_commands"]
    );
    let xml = std::fs::read_to_string(dir.join("permissions.xml")).expect("xml");
    assert!(xml.contains("<id>7</id>"), "{xml}");
    // Other domain ids than the governance's would make enclaves no peer accepts.
    let out = make(&ks, &["--enclave", "/lab/other", "--domains", "8"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(!ks.join("enclaves/lab/other").exists());
    let _ = std::fs::remove_dir_all(&ks);
}

#[test]
fn bad_arguments_are_refused_before_writing() {
    let ks = temp("bad");
    for args in [
        &["--enclave", "ratbot/gait"][..],
        &["--enclave", "/ratbot/gait:boss"],
        &["--enclave", "/ratbot/gait/"],
        &["--domains", "300"],
        &["--domains", "9-3"],
        &["--days", "x"],
    ] {
        let out = make(&ks, args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(!String::from_utf8_lossy(&out.stderr).is_empty());
    }
    assert!(!ks.exists(), "a refused run wrote {}", ks.display());
}
