"""A Dask scheduler and worker that serve no HTTP: the sweep's local cluster (sweep.local_cluster).

distributed's servers start a tornado HTTP server in their constructor whatever their dashboard options say
(the scheduler on the dashboard port, 8787; a worker on a free port), with routes that need no
authentication (prometheus metrics, /json, /info, /health). Here it is made and never listens; the rest of
the server runs as distributed's own.
"""
from __future__ import annotations

from distributed import Scheduler, Worker
from distributed.http.routing import RoutingApplication
from tornado.httpserver import HTTPServer


class _NoHttp:
    def start_http_server(self, routes, dashboard_address, default_port=0, ssl_options=None) -> None:
        # What the servers read later: an application (its handlers: none) and a server object, never bound.
        self.http_application = RoutingApplication([])
        self.http_server = HTTPServer(self.http_application)


class HttpFreeScheduler(_NoHttp, Scheduler):
    """distributed's Scheduler without its HTTP server."""


class HttpFreeWorker(_NoHttp, Worker):
    """distributed's Worker without its HTTP server (a nanny's worker_class)."""
