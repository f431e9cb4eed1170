"""Live advisory beside the face (MODEL §16): the model driven by telemetry, served over OPC UA.

:mod:`scraperflow.live.advisor` is the pure model (state and advice, no I/O, event time);
:mod:`scraperflow.live.server` and :mod:`scraperflow.live.replay` are the OPC UA edge (asyncua,
the optional ``live`` extra); :mod:`scraperflow.live.users` the users file with hashed passwords;
:mod:`scraperflow.live.inputs` the input forms (VFD frequency, per-drive power, motor currents) to a
sample; :mod:`scraperflow.live.source` telemetry pulled from the mine's server (``serve --source``).
"""

from scraperflow.live.advisor import Advice, Advisor, AdvisorSettings, InputStatus, Sample, advisor_for

__all__ = ["Advice", "Advisor", "AdvisorSettings", "InputStatus", "Sample", "advisor_for"]
