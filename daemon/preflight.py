"""What `teleopd run` would refuse, found before anything starts: the files a valid config names,
the link URL's form, and the stick mapping against the calibration.

``load_config`` checks each key on its own (types, ranges, choices). A config can pass that and
still not fly: its calibration file does not exist yet, or does not cover the axes the mapping
reads, or its link URL has no port. `teleopd check-config` and `teleopd run` both call
``deployment_problems``, so a config that check-config passes is one run accepts (run exits 2 on
the same problems, before the worker starts or the link connects). ``deployment_notes`` are
facts of this machine that do not make the config wrong (a serial device not plugged in yet).
"""

from __future__ import annotations

import os
from pathlib import Path

from daemon.config import DaemonConfig
from daemon.shaping import load_calibration

_HOST_PORT_SCHEMES = ("udpin://", "udpout://", "udp://", "tcpin://", "tcpout://", "tcp://")
_SERIAL_SCHEME = "serial://"


def deployment_problems(cfg: DaemonConfig) -> list[str]:
    """Every reason `teleopd run` would refuse ``cfg`` (empty: none); each names the key."""
    return [*_link_url_problems(cfg.link.url), *_calibration_problems(cfg)]


def deployment_notes(cfg: DaemonConfig) -> list[str]:
    """What on this machine would keep the config from connecting now, without making it wrong."""
    url = cfg.link.url
    if url.startswith(_SERIAL_SCHEME):
        device = url.removeprefix(_SERIAL_SCHEME).rpartition(":")[0]
        if device and not Path(device).exists():
            return [
                f"link.url: serial device {device} does not exist on this machine "
                "(teleopd run cannot connect until it does)"
            ]
    return []


def _link_url_problems(url: str) -> list[str]:
    """``udpin://HOST:PORT`` and its kin need a host (or none, for udpin) and a port 1-65535;
    ``serial://DEVICE:BAUD`` an absolute device path and a whole baud rate."""
    if url.startswith(_SERIAL_SCHEME):
        device, sep, baud = url.removeprefix(_SERIAL_SCHEME).rpartition(":")
        if not sep or not device.startswith("/") or not baud.isdigit() or int(baud) <= 0:
            return [
                f"link.url={url!r}: a serial URL is serial://DEVICE:BAUD with an absolute "
                "device path and a positive whole baud rate, e.g. serial:///dev/ttyAMA0:921600"
            ]
        return []
    scheme = next((s for s in _HOST_PORT_SCHEMES if url.startswith(s)), None)
    if scheme is None:  # load_config already refused any other scheme
        return []
    host, sep, port = url.removeprefix(scheme).rpartition(":")
    needs_host = scheme not in ("udpin://", "tcpin://")
    if not sep or not port.isdigit() or not 1 <= int(port) <= 65535 or (needs_host and not host):
        return [
            f"link.url={url!r}: expected {scheme}HOST:PORT with a port from 1 to 65535, e.g. "
            f"{scheme}127.0.0.1:14540"
        ]
    return []


def _calibration_problems(cfg: DaemonConfig) -> list[str]:
    """The calibration file exists, is one `teleopd joysticks --calibrate` wrote, and covers
    every axis the mapping reads. It holds raw SDL axis ranges, so it cannot go with SDL's
    GameController mapping (whose axes are numbered and scaled by SDL's mapping instead)."""
    stick = cfg.joystick
    path = stick.calibration_file
    if not path:
        return []
    key = "joystick.calibration_file"
    rewrite = (
        f"write it with `teleopd joysticks --calibrate --device N --output {path}` "
        "(as the user the service runs as)"
    )
    if stick.mapping == "gamecontroller":
        return [
            f"{key}={path!r} holds raw axis ranges, but joystick.mapping is 'gamecontroller': "
            "use joystick.mapping raw (or auto) with a calibration file, or remove the file"
        ]
    if not Path(path).exists():
        return [f"{key}={path!r} does not exist; {rewrite}"]
    if not os.access(path, os.R_OK):
        return [f"{key}={path!r} cannot be read by this user; run as the service's user"]
    try:
        calibration = load_calibration(path)
    except ValueError as exc:
        return [f"{key}: {exc}; {rewrite}"]
    missing = [
        f"joystick.{name}.axis={axis.axis}"
        for name, axis in zip(("speed", "yaw", "climb"), stick.axes, strict=True)
        if axis.axis not in calibration
    ]
    if missing:
        return [
            f"{key}={path!r} has axes {sorted(calibration)}, but the mapping reads "
            f"{', '.join(missing)}; calibrate that stick again or fix the axis numbers"
        ]
    return []
