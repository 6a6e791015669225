#!/usr/bin/env bash
# A demo DDS Security setup for the planner service (docs/dds.md, "Secure mode"), made with the
# openssl CLI: an identity CA, a permissions CA, the signed governance, and per node an X.509
# identity with its signed permissions.
#
#   scripts/dds_security.sh OUT [--days N] [--intruders]
#
# OUT/<node>/ holds what `mpdm node ... --security OUT/<node>` reads: identity_ca.pem, cert.pem,
# key.pem, permissions_ca.pem, governance.p7s, permissions.p7s. The nodes:
#   planner  reads the states and the road, writes predictions and decisions
#   sim      writes the states and the road, reads the decisions (the closed-loop simulator)
#   replay   writes the states and the road, reads the decisions (a recording played back)
#   monitor  reads the states, the road, predictions and decisions; writes nothing
#   map      writes the road (`mpdm node road`)
# --intruders adds the identities the security tests attack with:
#   outsider  everything self-made: its own CA, governance and allow-all permissions
#   expired   an identity of the real CA whose permissions (real CA) expired in 2021
# The CA keys stay in OUT/ca/. This is a demo PKI: a vehicle's keys belong in its HSM, and its
# CA offline.
set -euo pipefail

usage() { sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; }
out="" days=365 intruders=0
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --days) days=${2:?--days needs a number}; shift 2 ;;
    --intruders) intruders=1; shift ;;
    -*) echo "dds_security.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) [ -z "$out" ] || { echo "dds_security.sh: one OUT directory only" >&2; exit 2; }
       out=$1; shift ;;
  esac
done
[ -n "$out" ] || { usage >&2; exit 2; }
command -v openssl >/dev/null || { echo "dds_security.sh: openssl is not installed (apt-get install openssl)" >&2; exit 2; }
case "$days" in ''|*[!0-9]*) echo "dds_security.sh: --days must be a positive integer" >&2; exit 2 ;; esac

mkdir -p "$out/ca"
ca="$out/ca"
quiet() { "$@" >/dev/null 2>"$ca/openssl.err" || { cat "$ca/openssl.err" >&2; exit 1; }; }

# A self-signed CA: key and certificate.
make_ca() {  # name subject
  quiet openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -keyout "$ca/$1.key" -out "$ca/$1.pem" -days "$days" -subj "$2"
}

# An identity: key, and a certificate signed by identity CA $2.
make_identity() {  # dir identity_ca subject
  quiet openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -keyout "$1/key.pem" -out "$1/req.csr" -subj "$3"
  quiet openssl x509 -req -in "$1/req.csr" -CA "$ca/$2.pem" -CAkey "$ca/$2.key" \
    -CAcreateserial -out "$1/cert.pem" -days "$days"
  rm "$1/req.csr"
}

# S/MIME signature by permissions CA $1, as the DDS Security access control plugin reads it.
sign() {  # permissions_ca in.xml out.p7s
  quiet openssl smime -sign -in "$2" -text -out "$3" -signer "$ca/$1.pem" -inkey "$ca/$1.key"
}

governance_xml() {  # Every domain of the loopback scheme: only authenticated participants with
  # permissions join; discovery, liveliness and every topic's data are encrypted, and reading and
  # writing need permission.
  cat <<'EOF'
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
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
}

topics() {  # <topic> elements of the mpdm topics named by their short names
  for t in "$@"; do printf '            <topic>mpdm/%s</topic>\n' "$t"; done
}

permissions_xml() {  # subject not_before not_after "publish topics" "subscribe topics"
  cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="grant">
      <subject_name>$1</subject_name>
      <validity><not_before>$2</not_before><not_after>$3</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
EOF
  # shellcheck disable=SC2086
  [ -z "$4" ] || printf '        <publish>\n          <topics>\n%s\n          </topics>\n        </publish>\n' "$(topics $4)"
  # shellcheck disable=SC2086
  [ -z "$5" ] || printf '        <subscribe>\n          <topics>\n%s\n          </topics>\n        </subscribe>\n' "$(topics $5)"
  cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
}

now=$(date -u -d "-1 hour" +%Y-%m-%dT%H:%M:%S)  # an hour of clock skew between hosts
until=$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)
states="ego_state tracked_vehicles"
outputs="behavior_prediction planner_decision"

# One node: identity of CA $2, permissions (valid $3..$4) and governance signed by CA $5.
make_node() {  # name identity_ca not_before not_after permissions_ca "publish" "subscribe"
  local dir="$out/$1"
  mkdir -p "$dir"
  make_identity "$dir" "$2" "/O=vbin-mpdm/CN=$1"
  local subject
  subject=$(openssl x509 -in "$dir/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  permissions_xml "$subject" "$3" "$4" "$6" "$7" > "$dir/permissions.xml"
  sign "$5" "$dir/permissions.xml" "$dir/permissions.p7s"
  governance_xml > "$dir/governance.xml"
  sign "$5" "$dir/governance.xml" "$dir/governance.p7s"
  cp "$ca/$2.pem" "$dir/identity_ca.pem"
  cp "$ca/$5.pem" "$dir/permissions_ca.pem"
}

make_ca identity_ca "/O=vbin-mpdm/CN=vbin-mpdm identity CA"
make_ca permissions_ca "/O=vbin-mpdm/CN=vbin-mpdm permissions CA"
make_node planner identity_ca "$now" "$until" permissions_ca "$outputs" "$states road"
make_node sim identity_ca "$now" "$until" permissions_ca "$states road" "planner_decision"
make_node replay identity_ca "$now" "$until" permissions_ca "$states road" "planner_decision"
make_node monitor identity_ca "$now" "$until" permissions_ca "" "$states road $outputs"
make_node map identity_ca "$now" "$until" permissions_ca "road" ""
if [ "$intruders" = 1 ]; then
  make_ca outsider_ca "/O=vbin-mpdm/CN=vbin-mpdm identity CA"  # the same name, another key
  make_node outsider outsider_ca "$now" "$until" outsider_ca "$states road $outputs" \
    "$states road $outputs"
  make_node expired identity_ca 2020-01-01T00:00:00 2021-01-01T00:00:00 permissions_ca \
    "$states road $outputs" "$states road $outputs"
fi
rm -f "$ca/openssl.err" "$ca"/*.srl
echo "dds_security.sh: identities in $out/{planner,sim,replay,monitor,map$([ $intruders = 1 ] && echo ,outsider,expired)}; CA keys in $ca"
