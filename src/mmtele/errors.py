"""The package's exception hierarchy.

Every error that a user can cause (a bad scenario, a damaged log, a malformed packet) is raised as
one of these, with a message that names what was wrong and what would be valid. The CLI turns them
into a one-line message and a non-zero exit status, never a traceback. A bad sensor sample is not
an error: the robot side's input gate holds the last good value and counts it
(:mod:`mmtele.robot.gate`).
"""


class MmteleError(Exception):
    """Base class of every error that mmtele raises on purpose."""


class ScenarioError(MmteleError):
    """A scenario file is missing, unreadable, or has an unknown key or an invalid value."""


class PacketError(MmteleError):
    """A channel packet is truncated, corrupt, of the wrong version, late or replayed."""


class LogFileError(MmteleError):
    """A recorded run (Parquet, metrics) is missing or damaged."""


class BagError(MmteleError):
    """A ROS 2 bag cannot be written or read: missing, damaged, or without a needed topic."""


class RunFolderError(MmteleError):
    """A run folder cannot be claimed: it holds someone else's files, or a previous run that
    ``--force`` was not given to replace."""


class MissingExtraError(MmteleError):
    """A command needs an optional part of mmtele (an extra) that is not installed."""
