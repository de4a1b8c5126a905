"""The ASGI application of ``ttbi serve`` (Starlette): the page and its assets from the package
(no request leaves the machine), the JSON API (``API`` lists it; docs/web.md documents it), the
jobs' event streams. Every bad request is a 4xx with a message, and the server keeps serving.

Defence in depth for a server on localhost (docs/web.md, "Security model"): a state-changing
request (POST, DELETE) needs a JSON content type, so that a browser must ask first (a CORS
preflight, which this server never grants), and is refused (403) when its ``Origin`` is not the
server's own (``null`` included) or the browser marks it cross-site; scripts that send no
Origin keep working. Every answer carries a Content-Security-Policy (``default-src 'self'``,
``frame-ancestors 'none'``) and ``X-Content-Type-Options: nosniff``."""
from __future__ import annotations

import asyncio
import hmac
import json
import os
import shutil
from typing import Optional

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response, StreamingResponse
from starlette.routing import Route

import ttbi
from ttbi.web import api, engine
from ttbi.web.jobs import Jobs, NoSpace
from ttbi.web.schema import FieldErrors, case_from_request, form_schema, preset_lists

STATIC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "static")
MAX_BODY_BYTES = 16 * 1024 * 1024  # a case with a long sampled profile, or a report with its figures
TOKEN_COOKIE = "ttbi_token"
SAFE_METHODS = ("GET", "HEAD")
# The content types a state-changing request may carry: JSON (the upload: the file's bytes).
# Neither is one a page of another site can send without the browser asking first.
BODY_TYPES = {"/api/case/upload": ("application/json", "application/octet-stream")}
JSON_TYPES = ("application/json",)
SECURITY_HEADERS = {"Content-Security-Policy": "default-src 'self'; img-src 'self' data:; frame-ancestors 'none'; "
                                               "base-uri 'none'; form-action 'self'",
                    "X-Content-Type-Options": "nosniff", "X-Frame-Options": "DENY", "Referrer-Policy": "no-referrer",
                    "Cross-Origin-Resource-Policy": "same-origin"}
API = {
    "GET /api": "this list",
    "GET /api/presets": "trains, bridges and tracks of the presets, and the train library, each with its note",
    "GET /api/schema": "the case form: per table its fields with kind, unit, default and allowed values",
    "GET /api/case/default": "the seed case, resolved: {case, toml}",
    "POST /api/case/check": "{case} -> 200 {case: resolved} or 422 {errors: [{field, message}]}",
    "POST /api/case/live": "{case, line_speed_kmh} -> frequencies, deck mode shapes, Fig. 6.9 answer and reason",
    "POST /api/case/toml": "{case} -> the resolved case as a TOML file",
    "POST /api/case/upload?name=FILE": "body: a case .toml or a report .html -> {case, line_speed_kmh (a report's V)}",
    "POST /api/jobs": "{kind: assess|screen|run, case, options} -> 202 {id}",
    "GET /api/jobs": "every job's state",
    "GET /api/jobs/{id}": "{status, progress, files, error, ...}",
    "GET /api/jobs/{id}/events": "server-sent events: the job's state on every change, until it ends",
    "DELETE /api/jobs/{id}": "cancel a queued or running job (its processes stop at once); delete an ended job and its files",
    "POST /api/jobs/prune": "{ids} -> delete these ended jobs (the page offers those over the --keep-jobs limit)",
    "GET /api/options": "per job kind, the options it takes and their defaults",
    "GET /api/jobs/{id}/files/{name}": "one of the job's files by name (ttbi_job.zip: all of them)",
}


def _errors(e: FieldErrors, status: int = 422) -> JSONResponse:
    return JSONResponse({"errors": e.errors}, status_code=status)


def _fail(status: int, message: str, field: str = "request") -> JSONResponse:
    return JSONResponse({"errors": [{"field": field, "message": message}]}, status_code=status)


async def _body(request: Request) -> bytes:
    """The request body, at most MAX_BODY_BYTES (413 beyond, before it is all read)."""
    n = request.headers.get("content-length")
    if n is not None and (not n.isdigit() or int(n) > MAX_BODY_BYTES):
        raise _TooLarge()
    data = bytearray()
    async for chunk in request.stream():
        data += chunk
        if len(data) > MAX_BODY_BYTES:
            raise _TooLarge()
    return bytes(data)


class _TooLarge(Exception):
    pass


async def _json(request: Request):
    raw = await _body(request)
    try:
        return json.loads(raw.decode("utf-8") or "null")
    except (UnicodeDecodeError, ValueError, RecursionError) as e:
        raise FieldErrors([{"field": "body", "message": f"the body is not JSON: {str(e)[:200]}"}]) from None


def create_app(jobs: Jobs, token: Optional[str] = None, allowed_hosts=None) -> Starlette:  # noqa: C901  (a closure per route)
    """The application over ``jobs``. ``token``: required on every request (query ``token=``,
    header ``X-TTBI-Token`` or the cookie the page gets) when the server listens beyond the
    loopback interface. ``allowed_hosts``: the Host headers served (a page of another site
    reaching 127.0.0.1 through a rebound name is refused)."""

    def refused(request: Request) -> Optional[Response]:
        """The answer to a request that must not be served, else None."""
        if allowed_hosts is not None and request.headers.get("host", "").lower() not in allowed_hosts:
            return PlainTextResponse("unknown Host header", status_code=421)
        if token is not None:
            given = request.query_params.get("token") or request.headers.get("x-ttbi-token") or request.cookies.get(TOKEN_COOKIE) or ""
            if not hmac.compare_digest(given.encode(), token.encode()):
                return _fail(401, "a token is required: open the URL ttbi serve printed (…?token=…)", "token")
        if request.method in SAFE_METHODS:
            return None
        origin = request.headers.get("origin")
        own = "http://" + request.headers.get("host", "").lower()
        if origin is not None and origin.lower() != own:
            return _fail(403, f"Origin {origin}: a request from another page (or a file) is refused; this server "
                              f"serves its own page at {own}/ and scripts that send no Origin", "origin")
        if request.headers.get("sec-fetch-site", "same-origin") not in ("same-origin", "none"):
            return _fail(403, f"a {request.headers.get('sec-fetch-site')} request is refused: only this server's own "
                              "page may change its state", "origin")
        ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
        allowed = BODY_TYPES.get(request.url.path, JSON_TYPES)
        if ctype not in allowed:
            return _fail(415, f"Content-Type {ctype or '(none)'}: a {request.method} needs {' or '.join(allowed)}",
                         "content-type")
        return None

    def guarded(handler):
        async def wrapped(request: Request):
            resp = refused(request)
            if resp is None:
                try:
                    resp = await handler(request)
                except FieldErrors as e:
                    resp = _errors(e)
                except _TooLarge:
                    resp = _fail(413, f"the body is larger than {MAX_BODY_BYTES // (1024 * 1024)} MB", "body")
                except NoSpace as e:
                    resp = _fail(507, str(e), "storage")
                except OSError as e:
                    import errno
                    if e.errno not in (errno.ENOSPC, errno.EDQUOT):
                        raise
                    resp = _fail(507, f"no space left on device in the jobs folder {jobs.root}; free some space", "storage")
                except Exception as e:  # a bug: a 500 with one line, and the server goes on
                    resp = _fail(500, f"internal error: {type(e).__name__}: {e}")
                if token is not None and request.query_params.get("token"):
                    resp.set_cookie(TOKEN_COOKIE, token, httponly=True, samesite="strict", path="/")
            return resp
        return wrapped

    def job_of(request: Request):
        job = jobs.get(request.path_params["jid"])
        if job is None:
            raise _NotFound(f"no job {request.path_params['jid']!r}")
        return job

    async def index(request):
        if token is not None and request.query_params.get("token"):
            # the token leaves the URL (history, screenshots, a shared link): the cookie carries it
            from starlette.responses import RedirectResponse
            return RedirectResponse("/", status_code=303, headers={"Cache-Control": "no-store"})
        return FileResponse(os.path.join(STATIC, "index.html"), headers={"Cache-Control": "no-store"})

    async def favicon(request):
        return FileResponse(os.path.join(STATIC, "favicon.svg"), media_type="image/svg+xml")

    static_files = {n for n in os.listdir(STATIC) if os.path.isfile(os.path.join(STATIC, n))}

    async def static(request):
        name = request.path_params["name"]
        if name not in static_files:  # only the package's own assets, by name
            return _fail(404, f"no asset {name!r}", "name")
        return FileResponse(os.path.join(STATIC, name))

    async def api_index(request):
        return JSONResponse(API)

    async def presets(request):
        return JSONResponse(preset_lists())

    async def schema(request):
        return JSONResponse(form_schema())

    async def default_case(request):
        c = ttbi.Case()
        return JSONResponse({"case": ttbi.case_to_dict(c), "toml": ttbi.case_to_toml(c)})

    async def check(request):
        body = await _json(request)
        if not isinstance(body, dict) or "case" not in body:
            raise FieldErrors([{"field": "case", "message": "the body must be {\"case\": {...}}"}])
        c = await run_in_threadpool(case_from_request, body["case"])
        return JSONResponse({"case": ttbi.case_to_dict(c)})

    async def live(request):
        body = await _json(request)
        return JSONResponse(await run_in_threadpool(api.live, body))

    async def to_toml(request):
        body = await _json(request)
        c = case_from_request(body.get("case") if isinstance(body, dict) else body)
        return Response(ttbi.case_to_toml(c), media_type="application/toml",
                        headers={"Content-Disposition": 'attachment; filename="case.toml"'})

    async def upload(request):
        data = await _body(request)
        path = api.save_upload(jobs.root, request.query_params.get("name", ""), data)
        try:
            return JSONResponse(await run_in_threadpool(api.load_upload, path, request.query_params.get("name", "")))
        finally:  # the case is in the answer: the file is not kept
            shutil.rmtree(os.path.dirname(path), ignore_errors=True)

    async def submit(request):
        body = await _json(request)
        kind, case, options = await run_in_threadpool(api.check_job, body)
        try:
            job = jobs.submit(kind, case, options)
        except OverflowError as e:
            return _fail(429, str(e), "jobs")
        except RuntimeError as e:
            return _fail(503, str(e), "jobs")
        return JSONResponse({"id": job.id, "status": job.status}, status_code=202)

    async def list_jobs(request):
        return JSONResponse({"jobs": [j.state() for j in jobs.listed()],
                             "retention": {"keep": jobs.keep, "over_limit": jobs.over_limit()}})

    async def job_options(request):
        return JSONResponse({k: api.allowed_options(k) for k in api.KINDS})

    async def prune(request):
        body = await _json(request)
        ids = body.get("ids") if isinstance(body, dict) else None
        if not isinstance(ids, list) or not all(isinstance(i, str) for i in ids):
            raise FieldErrors([{"field": "ids", "message": "the body must be {\"ids\": [job ids]}"}])
        extra = sorted(set(body) - {"ids"})
        if extra:
            raise FieldErrors([{"field": extra[0], "message": f"{extra[0]}: unknown; the body is {{\"ids\": [job ids]}}"}])
        # Every id checked before anything is removed: an unknown or an unfinished job refuses the whole request.
        unknown = [i for i in ids if jobs.get(i) is None]
        if unknown:
            raise FieldErrors([{"field": "ids", "message": f"ids: no such job: {', '.join(unknown[:5])}"}])
        active = [i for i in ids if not jobs.get(i).ended]
        if active:
            return _fail(409, f"ids: {', '.join(active[:5])} not ended (cancel it first: DELETE /api/jobs/{{id}})", "ids")
        removed = []
        for jid in dict.fromkeys(ids):
            await run_in_threadpool(jobs.remove, jobs.get(jid))  # (rmtree off the event loop)
            removed.append(jid)
        return JSONResponse({"removed": removed})

    async def job_state(request):
        return JSONResponse(job_of(request).state())

    async def cancel(request):
        job = job_of(request)
        if job.ended:  # an ended job: deleted with its files
            await run_in_threadpool(jobs.remove, job)
            return JSONResponse({"id": job.id, "removed": True})
        await run_in_threadpool(jobs.cancel, job)
        return JSONResponse(job.state())

    async def events(request):
        job = job_of(request)

        async def stream():
            seen = -1
            while True:
                if job.version != seen:
                    seen = job.version
                    state = job.state()
                    yield f"event: state\ndata: {json.dumps(state)}\n\n"
                    if state["status"] in ("done", "failed", "cancelled", "missing"):
                        return
                if await request.is_disconnected():
                    return
                await asyncio.sleep(0.1)
        return StreamingResponse(stream(), media_type="text/event-stream", headers={"Cache-Control": "no-store"})

    async def job_file(request):
        job = job_of(request)
        name = request.path_params["name"]
        if job.vanished():
            return _fail(404, job.error, "id")
        path = job.file_path(name)  # only a name the job lists: no traversal, no absolute path
        if path is None:
            return _fail(404, f"job {job.id} has no file {name!r}; it has: {', '.join(job.files()) or 'none yet'}", "name")
        inline = request.query_params.get("inline") == "1"
        view = engine.page_view(name, path) if inline else None  # a kept old job: its verdicts' words
        if view is not None:
            return JSONResponse(view, headers={"Cache-Control": "no-store"})
        return FileResponse(path, filename=None if inline else name,
                            content_disposition_type="inline" if inline else "attachment")

    def nf(handler):
        async def wrapped(request):
            try:
                return await handler(request)
            except _NotFound as e:
                return _fail(404, str(e), "id")
        return wrapped

    routes = [
        Route("/", guarded(index)),
        Route("/static/{name}", guarded(static)),
        Route("/favicon.ico", guarded(favicon)),
        Route("/api", guarded(api_index)),
        Route("/api/presets", guarded(presets)),
        Route("/api/schema", guarded(schema)),
        Route("/api/case/default", guarded(default_case)),
        Route("/api/case/check", guarded(check), methods=["POST"]),
        Route("/api/case/live", guarded(live), methods=["POST"]),
        Route("/api/case/toml", guarded(to_toml), methods=["POST"]),
        Route("/api/case/upload", guarded(upload), methods=["POST"]),
        Route("/api/jobs", guarded(submit), methods=["POST"]),
        Route("/api/jobs", guarded(list_jobs), methods=["GET"]),
        Route("/api/jobs/prune", guarded(prune), methods=["POST"]),
        Route("/api/options", guarded(job_options)),
        Route("/api/jobs/{jid}", guarded(nf(job_state)), methods=["GET"]),
        Route("/api/jobs/{jid}", guarded(nf(cancel)), methods=["DELETE"]),
        Route("/api/jobs/{jid}/events", guarded(nf(events))),
        Route("/api/jobs/{jid}/files/{name:path}", guarded(nf(job_file))),
    ]

    async def not_found(request, exc):
        return _fail(getattr(exc, "status_code", 404), f"{request.method} {request.url.path}: "
                     f"{getattr(exc, 'detail', 'not found')} (the API: GET /api)")
    from starlette.middleware import Middleware
    return Starlette(routes=routes, exception_handlers={404: not_found, 405: not_found},
                     middleware=[Middleware(_SecurityHeaders)])


class _SecurityHeaders:
    """Every answer, the 404s and the event streams included, with ``SECURITY_HEADERS``."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        extra = [(k.lower().encode(), v.encode()) for k, v in SECURITY_HEADERS.items()]

        async def with_headers(message):
            if message["type"] == "http.response.start":
                message = dict(message, headers=list(message.get("headers", [])) + extra)
            await send(message)
        await self.app(scope, receive, with_headers)


class _NotFound(Exception):
    pass
