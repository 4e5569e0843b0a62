"""MAVLink 2 signing on the simulated vehicle's port, as ArduPilot does it
(libraries/GCS_MAVLink/GCS_Signing.cpp).

- SETUP_SIGNING (a message, no COMMAND_ACK) stores the key and activates it at once
  (`handle_setup_signing` -> `load_signing_key`); a key of 32 zero bytes with a zero
  timestamp turns signing off again.
- With a key, every packet the vehicle sends is signed (MAVLINK_SIGNING_FLAG_SIGN_OUTGOING)
  and an unsigned or badly signed packet is dropped, but for RADIO_STATUS and RADIO
  (`accept_unsigned_callback`'s list: a SiK radio's own packets). ArduPilot also accepts
  everything unsigned on channel 0 (the USB port); this vehicle's port is a telemetry port.
- The timestamp: the key's `initial_timestamp` plus one minute (`load_signing_key`), raised
  to the GPS time once the vehicle has a fix (`update_signing_timestamp`): here at once,
  from the clock, as if its GPS already had a fix.

pymavlink's `MAVLink.signing` does the cryptography; dropped packets come out of the
parser as BAD_DATA, counted by the endpoint, and by pymavlink in `reject_count`.
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from flyer.link.mavlink import MavlinkEndpoint
from flyer.link.signing import KEY_BYTES, signing_timestamp

UNSIGNED_ACCEPTED = frozenset({mavlink2.MAVLINK_MSG_ID_RADIO_STATUS, mavlink2.MAVLINK_MSG_ID_RADIO})
LOAD_MARGIN = 60 * 100 * 1000  # load_signing_key: one minute past the stored timestamp (10 us)
TELEMETRY_LINK_ID = 1  # signing.link_id = the channel: SERIAL1, the first telemetry port


def _accept_unsigned(_codec: Any, msg_id: int) -> bool:
    return msg_id in UNSIGNED_ACCEPTED


class VehicleSigning:
    """The signing state of one port's codec (pymavlink's `MAVLink.signing`)."""

    def __init__(self, codec: Any, link_id: int = TELEMETRY_LINK_ID) -> None:
        self.codec = codec
        self.link_id = link_id
        self.setups = 0  # SETUP_SIGNING messages taken

    @property
    def enabled(self) -> bool:
        return self.codec.signing.secret_key is not None

    def load(self, key: bytes, stored_timestamp: int = 0) -> None:
        """Activate `key` (load_signing_key); all zeros with timestamp 0: signing off."""
        sig = self.codec.signing
        if len(key) != KEY_BYTES:
            raise ValueError(f"a signing key is {KEY_BYTES} bytes, got {len(key)}")
        if stored_timestamp == 0 and not any(key):
            sig.secret_key = None
            sig.sign_outgoing = False
            sig.allow_unsigned_callback = None
            return
        sig.secret_key = bytes(key)
        sig.link_id = self.link_id
        sig.timestamp = max(stored_timestamp + LOAD_MARGIN, signing_timestamp())
        sig.sign_outgoing = True
        sig.allow_unsigned_callback = _accept_unsigned

    def setup(self, msg: Any) -> bool:
        """A SETUP_SIGNING message for this vehicle: store and activate its key."""
        raw = msg.secret_key
        key = bytes(raw) if not isinstance(raw, bytes) else raw
        if len(key) != KEY_BYTES:
            return False
        self.load(key, int(msg.initial_timestamp))
        self.setups += 1
        return True

    def counts(self) -> dict[str, int]:
        sig = self.codec.signing
        return {"good": sig.goodsig_count, "bad_signature": sig.badsig_count,
                "rejected": sig.reject_count, "unsigned_accepted": sig.unsigned_count}  # fmt: skip


class VehiclePort(MavlinkEndpoint):
    """The vehicle's end of a udpin link. A serial radio or a TCP client gets the vehicle's
    packets whether or not its own pass the signing check; over udpin the endpoint learns
    where to send only from a valid packet, so a GCS whose packets are all dropped for
    their signing would hear nothing. Here a packet dropped for its signing still tells
    where the GCS is, as the wire would."""

    def _datagram_from(self, data: bytes, addr: tuple[Any, ...]) -> None:
        rejected = self.mav.signing.reject_count
        super()._datagram_from(data, addr)
        transport = self._transport
        if (
            self.url.scheme == "udpin" and self._udp_peer is None and transport is not None
            and self.mav.signing.reject_count > rejected
        ):
            self._udp_peer = addr
            self._set_writer(lambda d: transport.sendto(d, addr))  # type: ignore[attr-defined]


__all__ = ["UNSIGNED_ACCEPTED", "VehiclePort", "VehicleSigning"]
