"""wmrlab: the Python client of the wmrlab server (docs/python.md).

    import wmrlab
    client = wmrlab.Client("http://127.0.0.1:8080")
    run = client.run("rmpc-kinematic")
    columns = run.series(["t", "x_e", "y_e"])   # {channel: numpy array}

Standard library plus numpy; pandas, tqdm and websocket-client are used when installed.
Modules: client (Client), runs (Run), campaigns (Batch, Tuning), series (the f64 decoding),
compare, errors, progress. (The external controller of issue 15 will join as its own module.)
"""

from .campaigns import Batch, Tuning
from .client import Client
from .errors import (ApiError, BadRequest, Conflict, ConnectionFailed, Forbidden, Issue, NotFound, PayloadTooLarge,
                     ServerError, TooManyRequests, Unauthorized, WaitTimeout, WmrlabError)
from .runs import ACTIVE_RUN_STATUSES, Run

__version__ = "0.1.0"

__all__ = ["Client", "Run", "Batch", "Tuning", "ApiError", "BadRequest", "Unauthorized", "Forbidden", "NotFound",
           "Conflict", "PayloadTooLarge", "TooManyRequests", "ServerError", "ConnectionFailed", "WaitTimeout",
           "WmrlabError", "Issue", "ACTIVE_RUN_STATUSES", "__version__"]
