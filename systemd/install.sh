#!/usr/bin/env bash
# Install the gateway as a system service: a venv in /opt/gateway, the unit, a config under
# /etc/gateway, a dedicated user, recordings in /var/lib/gateway/recordings.
# Run from a checkout as root:  sudo systemd/install.sh [CONFIG.toml]
set -euo pipefail
src="$(cd "$(dirname "$0")/.." && pwd)"
config="${1:-$src/config/example.toml}"
id gateway >/dev/null 2>&1 || useradd --system --home-dir /var/lib/gateway --shell /usr/sbin/nologin \
    --groups dialout gateway
python3 -m venv /opt/gateway
/opt/gateway/bin/pip install -q "$src"
install -d -m 0755 /etc/gateway
if [ ! -e /etc/gateway/gateway.toml ]; then
    install -m 0644 "$config" /etc/gateway/gateway.toml.new
    # recordings under the service's state directory (the only place the unit lets it write):
    # record.dir set by a TOML-aware edit that changes nothing else, or the install stops here
    /opt/gateway/bin/python "$src/systemd/set_record_dir.py" /etc/gateway/gateway.toml.new \
        /var/lib/gateway/recordings
    mv /etc/gateway/gateway.toml.new /etc/gateway/gateway.toml
    echo "config: installed $config as /etc/gateway/gateway.toml (record.dir = /var/lib/gateway/recordings)"
else
    echo "config: keeping the existing /etc/gateway/gateway.toml ($config not installed;" \
         "its record.dir must be under /var/lib/gateway)"
fi
install -m 0644 "$src/systemd/gateway.service" /etc/systemd/system/gateway.service
/opt/gateway/bin/gateway check-config -c /etc/gateway/gateway.toml
systemctl daemon-reload
systemctl enable --now gateway.service
echo "installed; logs: journalctl -u gateway -f ; status: systemctl status gateway"
