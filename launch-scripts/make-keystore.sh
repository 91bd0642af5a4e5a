#!/bin/sh
# make-keystore.sh: a DDS Security keystore for the ratbot graph, with openssl only (no ROS).
#
# The same layout as `ros2 security create_keystore` + `create_enclave`, so a node reads
# an SROS2 keystore and ROS 2 nodes read this one:
#
#   KEYSTORE/public/{ca.cert.pem, identity_ca.cert.pem, permissions_ca.cert.pem}
#   KEYSTORE/private/{ca.key.pem, identity_ca.key.pem, permissions_ca.key.pem}
#   KEYSTORE/enclaves/{governance.xml, governance.p7s}
#   KEYSTORE/enclaves/<enclave path>/{cert.pem, key.pem, identity_ca.cert.pem,
#       permissions_ca.cert.pem, governance.p7s, permissions.xml, permissions.p7s}
#
# One CA (ECDSA P-256) is both the identity CA and the permissions CA, as SROS2 makes it
# (the identity_ca/permissions_ca files are symlinks to ca.*). The governance refuses
# unauthenticated participants, checks every participant's permissions, and encrypts
# discovery, liveliness and the data of every topic (SROS2's default governance). Each
# enclave gets a certificate with subject CN=<enclave path> and a permissions document
# for that subject; what it may publish and subscribe to depends on its role:
#
#   operator    the laptop (drives and records): publishes anything but
#               rt/joint_commands; subscribes to anything but rt/joint_commands, so the
#               robot's servo commands never cross the lab link
#   controller  gait and spine: anything but rt/gait/command and rt/estop
#   observer    every other robot node (the mock, the servo bridge, the IMU): publishes
#               anything but rt/gait/command, rt/estop and rt/joint_commands
#   viewer      a laptop that may only watch: publishes nothing of the three, and
#               subscribes to anything but rt/joint_commands
#
# A role may subscribe to every topic it is not denied. Default enclaves, named after the
# nodes (a node's enclave is its fully qualified name unless --enclave says otherwise):
# /ratbot_gait and /ratbot_spine (controller), /ratbot_mock, /ratbot_servo_bridge and
# /ratbot_imu and /ratbot_robot_record (observer: the recorder of robot.sh and mock.sh),
# /ratbot_ctl and /ratbot_record (operator), /ratbot_viz and /ratbot_status (viewer: the
# bring-ups' status line).
#
# usage: launch-scripts/make-keystore.sh [options] KEYSTORE
#   --enclave PATH[:ROLE]  make this enclave (repeatable; ROLE defaults to viewer); with
#                          any --enclave, only the named ones are made
#   --domains MIN-MAX|ID   domain ids the governance and permissions cover (default 0-232)
#   --days N               validity of the certificates and permissions (default 3650)
#
# A KEYSTORE that already has a CA keeps it and its governance: the enclaves are added
# or remade, as `ros2 security create_enclave` does, for the governance's domain ids
# (--domains must then name the same ones). Private keys are written 0600.
# Exit status: 0; 1 when openssl fails; 2 on usage.
set -eu

usage() { sed -n '2,/^# Exit status/p' "$0" >&2; exit 2; }
die() { echo "make-keystore.sh: $*" >&2; exit 1; }
die_usage() { echo "make-keystore.sh: $*" >&2; echo "see the header of $0 for usage" >&2; exit 2; }

domains=0-232
domains_given=0
days=3650
enclaves=""
keystore=""
while [ "$#" -gt 0 ]; do
  case "$1" in
    --enclave) [ "$#" -ge 2 ] || die_usage "--enclave needs a value"; enclaves="$enclaves $2"; shift 2 ;;
    --domains) [ "$#" -ge 2 ] || die_usage "--domains needs a value"; domains=$2; domains_given=1; shift 2 ;;
    --days) [ "$#" -ge 2 ] || die_usage "--days needs a value"; days=$2; shift 2 ;;
    -h|--help) usage ;;
    -*) die_usage "unknown option $1" ;;
    *) [ -z "$keystore" ] || die_usage "one KEYSTORE, got $keystore and $1"; keystore=$1; shift ;;
  esac
done
[ -n "$keystore" ] || die_usage "no KEYSTORE directory given"
command -v openssl >/dev/null || die "openssl is not installed"
case "$days" in ''|*[!0-9]*) die_usage "--days wants a whole number, got $days" ;; esac
case "$domains" in
  *-*) dmin=${domains%-*}; dmax=${domains#*-} ;;
  *) dmin=$domains; dmax=$domains ;;
esac
for d in "$dmin" "$dmax"; do
  case "$d" in ''|*[!0-9]*) die_usage "--domains wants ID or MIN-MAX (0..=232), got $domains" ;; esac
  [ "$d" -le 232 ] || die_usage "--domains: $d is above 232"
done
[ "$dmin" -le "$dmax" ] || die_usage "--domains: $dmin is above $dmax"
if [ -z "$enclaves" ]; then
  enclaves="/ratbot_gait:controller /ratbot_spine:controller /ratbot_mock:observer
    /ratbot_servo_bridge:observer /ratbot_imu:observer /ratbot_robot_record:observer
    /ratbot_ctl:operator /ratbot_record:operator /ratbot_viz:viewer /ratbot_status:viewer"
fi
# Validate every enclave before writing anything: a ROS 2 namespace-like absolute path.
for e in $enclaves; do
  path=${e%%:*}
  role=viewer
  case "$e" in *:*) role=${e#*:} ;; esac
  case "$role" in operator|controller|observer|viewer) ;; *) die_usage "enclave $path: unknown role $role (operator, controller, observer, viewer)" ;; esac
  case "$path" in
    /) die_usage "enclave path / is the keystore's enclaves directory itself" ;;
    /*) ;;
    *) die_usage "enclave path $path must start with /" ;;
  esac
  case "$path" in *//*|*/|*[!A-Za-z0-9_/]*) die_usage "enclave path $path: only /-separated [A-Za-z0-9_] names" ;; esac
done

umask 077
mkdir -p "$keystore/public" "$keystore/private" "$keystore/enclaves"
ks=$(cd "$keystore" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# A fixed configuration, so the user's openssl.cnf changes nothing (string types, extensions).
cat > "$tmp/openssl.cnf" <<'EOF'
[req]
distinguished_name = dn
string_mask = utf8only
utf8 = yes
prompt = no
[dn]
[ca_ext]
basicConstraints = critical, CA:true, pathlen:1
keyUsage = critical, keyCertSign, cRLSign, digitalSignature
subjectKeyIdentifier = hash
[leaf_ext]
basicConstraints = critical, CA:false
keyUsage = critical, digitalSignature, keyAgreement
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid
EOF
ossl() { openssl "$@" 2>"$tmp/err" || { cat "$tmp/err" >&2; die "openssl $1 failed"; }; }
new_key() { ossl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1"; }
sign() { # sign FILE.xml OUT.p7s: S/MIME clear-signed by the permissions CA, as SROS2 does
  ossl smime -sign -text -md sha256 -in "$1" -out "$2" \
    -signer "$ks/public/permissions_ca.cert.pem" -inkey "$ks/private/permissions_ca.key.pem"
}
now=$(date -u +%Y-%m-%dT%H:%M:%S)
until=$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)
if [ "$dmin" = "$dmax" ]; then
  domain_xml="<id>$dmin</id>"
else
  domain_xml="<id_range><min>$dmin</min><max>$dmax</max></id_range>"
fi
# An existing governance fixes the domain ids (the enclaves must cover the same).
gov_domains() { sed -n '/<domains>/,/<\/domains>/p' "$1" | grep -v 'domains>' | tr -d ' \n'; }
if [ -f "$keystore/enclaves/governance.p7s" ] && [ -f "$keystore/enclaves/governance.xml" ] &&
   [ -f "$keystore/private/ca.key.pem" ]; then
  existing=$(gov_domains "$keystore/enclaves/governance.xml")
  if [ "$domains_given" = 1 ] && [ "$existing" != "$domain_xml" ]; then
    die_usage "the keystore's governance covers $existing, not --domains $domains (make a new keystore)"
  fi
  domain_xml=$existing
fi

# The CA, unless the keystore has one.
if [ ! -f "$ks/private/ca.key.pem" ] || [ ! -f "$ks/public/ca.cert.pem" ]; then
  new_key "$ks/private/ca.key.pem"
  ossl req -config "$tmp/openssl.cnf" -new -x509 -key "$ks/private/ca.key.pem" -subj "/CN=ratbotCA" \
    -days "$days" -sha256 -extensions ca_ext -out "$ks/public/ca.cert.pem"
  rm -f "$ks/enclaves/governance.xml" "$ks/enclaves/governance.p7s"
fi
for kind in identity_ca permissions_ca; do
  ln -sfn ca.cert.pem "$ks/public/$kind.cert.pem"
  ln -sfn ca.key.pem "$ks/private/$kind.key.pem"
done
chmod 0644 "$ks/public/ca.cert.pem"

# The governance (DDS Security 1.1, omg_shared_ca_governance.xsd; SROS2's default rules).
if [ ! -f "$ks/enclaves/governance.p7s" ]; then
  cat > "$ks/enclaves/governance.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
    <domain_access_rules>
        <domain_rule>
            <domains>
                $domain_xml
            </domains>
            <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
            <enable_join_access_control>true</enable_join_access_control>
            <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
            <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
            <rtps_protection_kind>SIGN</rtps_protection_kind>
            <topic_access_rules>
                <topic_rule>
                    <topic_expression>*</topic_expression>
                    <enable_discovery_protection>true</enable_discovery_protection>
                    <enable_liveliness_protection>true</enable_liveliness_protection>
                    <enable_read_access_control>true</enable_read_access_control>
                    <enable_write_access_control>true</enable_write_access_control>
                    <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
                    <data_protection_kind>ENCRYPT</data_protection_kind>
                </topic_rule>
            </topic_access_rules>
        </domain_rule>
    </domain_access_rules>
</dds>
EOF
  sign "$ks/enclaves/governance.xml" "$ks/enclaves/governance.p7s"
  chmod 0644 "$ks/enclaves/governance.xml" "$ks/enclaves/governance.p7s"
fi

# The topics a role may not publish, and may not subscribe to (DDS topic names: ROS 2
# topic /x is rt/x).
denied_publish() {
  case "$1" in
    operator) echo "rt/joint_commands" ;;
    controller) echo "rt/gait/command rt/estop" ;;
    observer|viewer) echo "rt/gait/command rt/estop rt/joint_commands" ;;
  esac
}
denied_subscribe() {
  case "$1" in
    operator|viewer) echo "rt/joint_commands" ;;
  esac
}
# <publish> or <subscribe> (ACTION) of TOPICS, for a deny rule; nothing without topics.
deny_block() {
  [ -n "$2" ] || return 0
  printf '\n                <%s>\n                    <topics>' "$1"
  for t in $2; do printf '\n                        <topic>%s</topic>' "$t"; done
  printf '\n                    </topics>\n                </%s>' "$1"
}

for e in $enclaves; do
  path=${e%%:*}
  role=viewer
  case "$e" in *:*) role=${e#*:} ;; esac
  dir="$ks/enclaves${path}"
  mkdir -p "$dir"
  rel=$(echo "${path#/}" | sed 's|[^/][^/]*|..|g')  # from the enclave up to enclaves/
  ln -sfn "$rel/../public/identity_ca.cert.pem" "$dir/identity_ca.cert.pem"
  ln -sfn "$rel/../public/permissions_ca.cert.pem" "$dir/permissions_ca.cert.pem"
  ln -sfn "$rel/governance.p7s" "$dir/governance.p7s"

  new_key "$dir/key.pem"
  # -subj separates attributes with /: escape the ones of the path.
  subj="/CN=$(echo "$path" | sed 's|/|\\/|g')"
  ossl req -config "$tmp/openssl.cnf" -new -key "$dir/key.pem" -subj "$subj" -out "$tmp/req.pem"
  serial=0x$(openssl rand -hex 16)
  ossl x509 -req -in "$tmp/req.pem" -CA "$ks/public/identity_ca.cert.pem" \
    -CAkey "$ks/private/identity_ca.key.pem" -set_serial "$serial" -days "$days" -sha256 \
    -extfile "$tmp/openssl.cnf" -extensions leaf_ext -out "$dir/cert.pem"
  chmod 0644 "$dir/cert.pem"

  deny="$(deny_block publish "$(denied_publish "$role")")$(deny_block subscribe "$(denied_subscribe "$role")")"
  # Rules apply in order: the deny rule first, then everything else is allowed.
  cat > "$dir/permissions.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
    <permissions>
        <grant name="$path">
            <subject_name>CN=$path</subject_name>
            <validity>
                <not_before>$now</not_before>
                <not_after>$until</not_after>
            </validity>
            <deny_rule>
                <domains>
                    $domain_xml
                </domains>$deny
            </deny_rule>
            <allow_rule>
                <domains>
                    $domain_xml
                </domains>
                <publish>
                    <topics>
                        <topic>*</topic>
                    </topics>
                </publish>
                <subscribe>
                    <topics>
                        <topic>*</topic>
                    </topics>
                </subscribe>
            </allow_rule>
            <default>DENY</default>
        </grant>
    </permissions>
</dds>
EOF
  sign "$dir/permissions.xml" "$dir/permissions.p7s"
  chmod 0644 "$dir/permissions.xml" "$dir/permissions.p7s"
  echo "make-keystore.sh: enclave $path ($role) in $dir"
done
