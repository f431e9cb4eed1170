"""Live advisory beside the face (MODEL §16): the model driven by telemetry, served over OPC UA.

:mod:`scraperflow.live.advisor` is the pure model (state and advice, no I/O, event time);
:mod:`scraperflow.live.server` and :mod:`scraperflow.live.replay` are the OPC UA edge (asyncua,
the optional ``live`` extra); :mod:`scraperflow.live.users` the users file with hashed passwords.
"""

from scraperflow.live.advisor import Advice, Advisor, AdvisorSettings, InputStatus, Sample, advisor_for

__all__ = ["Advice", "Advisor", "AdvisorSettings", "InputStatus", "Sample", "advisor_for"]
