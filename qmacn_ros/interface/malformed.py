"""Inputs that cannot be used: the exception the codecs raise, and the environment digest's check."""

from __future__ import annotations

PROFILE_MISMATCH = "profile_mismatch"  # made under another env section (interface.profile.env_digest)


class MalformedError(ValueError):
    """A received message or parameter packet cannot be used; ``reason`` names the drop-counter key."""

    def __init__(self, reason: str, message: str) -> None:
        self.reason = reason
        super().__init__(f"{reason}: {message}")


def check_env_digest(received: str, expected: str, what: str, reason: str = PROFILE_MISMATCH) -> None:
    """Raise MalformedError(``reason``) unless ``received`` is this node's environment digest ``expected``:
    data made under another env section would be normalised with the wrong scales, so it is never used."""
    if received != expected:
        raise MalformedError(reason, f"{what} has env digest {received or '(none)'}, this node's is "
                                     f"{expected}: was it started with a different profile than the sim?")
