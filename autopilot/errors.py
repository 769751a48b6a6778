"""The project's exception tree.

Local misuse (a caller breaking a contract) is an error raised here, as in h11: a bug in the
caller. Remote misbehaviour (bytes or requests from the other end) is not raised: it is counted,
reported and survived where it arrives.
"""


class AutopilotError(Exception):
    """Base of every error this package raises on purpose."""


class VehicleFileError(AutopilotError):
    """A vehicle file that cannot be used; the message names the file, the item and the key."""


class LinkError(AutopilotError):
    """Base for link errors."""


class LocalLinkError(LinkError):
    """This side used a link object wrongly (a bug in the caller)."""


class ParamError(AutopilotError):
    """A parameter name or value that is refused; the message is the reason."""


class MissionError(AutopilotError):
    """A mission or mission item that is refused; the message is the reason."""
