"""config/udev/20-leela_USB.rules: each CP2102 serial gets its symlink, and only root and the
dialout group may open the ports (thesis 7.5, table 7.2)."""
import os
import re
import subprocess

RULES = os.path.join(os.path.dirname(__file__), "..", "..", "config", "udev", "20-leela_USB.rules")
INSTALL = os.path.join(os.path.dirname(__file__), "..", "..", "scripts", "install_udev_rules.sh")
EXPECTED = {"BR_RPLIDAR_01": "usbLidar", "BR_MDRIVER_01": "usbLeela", "BR_DOCK_01": "usbDock"}
KEY = re.compile(r'\s*([A-Z]+(?:\{[^}]+\})?)\s*(==|\+=|=)\s*"([^"]*)"\s*(?:,|$)')


def parse_rules(path):
    """The rules as lists of (key, operator, value), comments and blank lines skipped."""
    rules = []
    with open(path) as f:
        for number, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            pairs, pos = [], 0
            while pos < len(line):
                m = KEY.match(line, pos)
                assert m, f"line {number}: cannot parse from {line[pos:]!r}"
                pairs.append(m.groups())
                pos = m.end()
            rules.append(pairs)
    return rules


def test_each_serial_gets_its_symlink_and_safe_permissions():
    rules = parse_rules(RULES)
    assert len(rules) == len(EXPECTED)
    found = {}
    for pairs in rules:
        keys = {(k, op): v for k, op, v in pairs}
        assert keys[("SUBSYSTEM", "==")] == "tty"
        assert keys[("ATTRS{idVendor}", "==")] == "10c4" and keys[("ATTRS{idProduct}", "==")] == "ea60"
        assert keys[("MODE", "=")] == "0660" and keys[("GROUP", "=")] == "dialout"
        found[keys[("ATTRS{serial}", "==")]] = keys[("SYMLINK", "+=")]
    assert found == EXPECTED


def test_no_port_is_world_writable():
    for pairs in parse_rules(RULES):
        for key, _, value in pairs:
            if key == "MODE":
                assert int(value, 8) & 0o007 == 0, f"MODE {value} gives access to everyone"


def test_nodes_open_the_symlinks():
    with open(os.path.join(os.path.dirname(RULES), "..", "dock_connector.yaml")) as f:
        assert re.search(r"^port:\s*/dev/usbDock\b", f.read(), re.M)


def test_install_script_copies_the_rules(tmp_path):
    if os.geteuid() != 0:
        import pytest
        pytest.skip("the install script refuses to run without root")
    env = dict(os.environ, UDEV_RULES_DIR=str(tmp_path))
    subprocess.run(["bash", INSTALL], check=True, env=env, stdout=subprocess.PIPE)
    installed = tmp_path / "20-leela_USB.rules"
    with open(RULES) as f:
        assert installed.read_text() == f.read()
    assert oct(installed.stat().st_mode & 0o777) == "0o644"
