"""wmrlab: the Python client of the wmrlab server (docs/python.md).

    import wmrlab
    client = wmrlab.Client("http://127.0.0.1:8080")
    run = client.run("rmpc-kinematic")
    columns = run.series(["t", "x_e", "y_e"])   # {channel: numpy array}

Standard library plus numpy; pandas, tqdm and websocket-client are used when installed.
Modules: client (Client), runs (Run), campaigns (Batch, Tuning), series (the f64 decoding),
compare, errors, progress; controller (Controller, Parameter, Diagnostic, Observation: a law
in Python run in the server's loop, docs/external-controllers.md), controller_protocol and
controller_links (its loop and transports), serve_controller (python3 -m wmrlab.serve_controller).
"""

from .campaigns import Batch, Tuning
from .client import Client
from .controller import Controller, Diagnostic, Observation, Parameter, Reference, Setup
from .controller_protocol import Ending, ProtocolError
from .errors import (ApiError, BadRequest, Conflict, ConnectionFailed, Forbidden, Issue, NotFound, PayloadTooLarge,
                     ServerError, TooManyRequests, Unauthorized, WaitTimeout, WmrlabError)
from .runs import ACTIVE_RUN_STATUSES, Run

__version__ = "0.1.0"

__all__ = ["Client", "Run", "Batch", "Tuning", "ApiError", "BadRequest", "Unauthorized", "Forbidden", "NotFound",
           "Conflict", "PayloadTooLarge", "TooManyRequests", "ServerError", "ConnectionFailed", "WaitTimeout",
           "WmrlabError", "Issue", "ACTIVE_RUN_STATUSES", "Controller", "Parameter", "Diagnostic", "Observation",
           "Reference", "Setup", "Ending", "ProtocolError", "__version__"]
