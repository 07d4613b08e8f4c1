"""`teleopd sim --stick mavlink`: the pilot at a simulated ground station, the daemon flying from
what the autopilot forwards.

``fly_ground_stick`` wires it: the ground stick on the link (``daemon.ground_stick``), the
pilot's hand (the simulated pilot, or ``use_joystick``: a real stick on this computer sent as
QGroundControl would), the simulated ground station (``lab.simgcs``) sending it through the
radio model to ``gcs_link`` (the mock's ground-station port, or an external autopilot's), then
``lab.flight.fly``. It returns the ``GroundFlight`` (service, reader, ground station)
that the sim's summary and ``bench ground_stick`` read.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any


@dataclass
class GroundFlight:
    """What a ground-stick flight leaves behind for summaries and benchmarks."""

    service: Any
    reader: Any
    gcs: Any
    radio: Any


async def fly_ground_stick(
    cfg: Any,
    link: Any,
    gcs_link: Any,
    trace: Any,
    *,
    radio: str = "sik",
    use_joystick: bool = False,
    stop: Any = None,
    status: bool = True,
    status_dir: str | None = None,
    service_hook: Any = None,
    reader_hook: Any = None,
) -> GroundFlight:
    """Fly ``cfg.sim`` with the stick at a simulated ground station (module doc)."""
    from daemon.ground_stick import ground_stick_on
    from lab.flight import fly, make_pilot
    from lab.simgcs import PilotHand, SimulatedGroundStation, UsbHand
    from lab.simpilot import SimulatedPilotStick
    from sim.radio import radio_preset

    joystick = dataclasses.replace(cfg.joystick, source="mavlink")
    cfg = dataclasses.replace(cfg, joystick=joystick)
    reader = ground_stick_on(link, joystick, cfg.control.centre_tolerance)
    if reader_hook is not None:
        reader_hook(reader)
    simulated = None
    if use_joystick:
        hand = UsbHand(joystick, cfg.control.centre_tolerance)
        if not hand.connected:
            from daemon.firstrun import no_joystick_message
            from daemon.joystick import describe_joysticks

            raise RuntimeError(no_joystick_message(joystick.device, describe_joysticks()))
    else:
        simulated = SimulatedPilotStick(make_pilot(cfg, trace.path), lambda: link.telemetry)
        hand = PilotHand(simulated, joystick)
    model = radio_preset(radio) if isinstance(radio, str) else radio
    gcs = SimulatedGroundStation(
        gcs_link,
        link.source.system_id,
        model,
        hand,
        hand_rate_hz=cfg.control.rate_hz,
        seed=cfg.sim.seed,
        system_id=joystick.gcs_system_id,
        component_id=joystick.gcs_component_id or 190,
        z_range=reader.z_range,
    )
    gcs.start_thread()  # its own thread: a stall of this loop must not silence the radio
    try:
        service = await fly(
            cfg,
            link,
            reader,
            simulated=simulated,
            trace=trace,
            stop=stop,
            status=status,
            status_dir=status_dir,
            service_hook=service_hook,
        )
    finally:
        gcs.stop_thread()
    return GroundFlight(service, reader, gcs, model)


def ground_summary(flight: GroundFlight, trace: Any, period_s: float) -> dict[str, Any]:
    """The sim's summary plus ``ground_stick``: the radio's and the reader's counters."""
    from lab.flight_trace import summary

    out = summary(flight.service.stats, trace, period_s)
    channel, stats = flight.gcs.channel, flight.service.stats
    out["ground_stick"] = {
        "radio": flight.radio.name,
        "sent": channel.sent,
        "lost": channel.lost,
        "duplicated": channel.duplicated,
        "reordered": channel.reordered,
        **flight.reader.counters.as_dict(),
        "input_losses": stats.input_losses,
        "input_loss_exits": stats.input_loss_exits,
        "reengagements": stats.reengagements,
        "hand_errors": flight.gcs.hand_errors,
    }
    return out
