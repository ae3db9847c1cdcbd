"""The local web stack shared by the labelling page and the study pages.

A token-guarded standard-library HTTP server for one HTML file with vanilla JavaScript
(:mod:`~sb3_teampref.localweb.server`), and the fsynced journal every answer and action is
written to before the server replies (:mod:`~sb3_teampref.localweb.journal`).
"""

from sb3_teampref.localweb.journal import Journal, read_journal, utc_now
from sb3_teampref.localweb.server import HttpError, LocalServer, RawReply, Route, page_template

__all__ = ["HttpError", "Journal", "LocalServer", "RawReply", "Route", "page_template", "read_journal", "utc_now"]
