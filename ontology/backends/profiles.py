"""Store profiles: what ``TASKKB_STORE=<server>+http://...`` means for each SPARQL server.

A profile knows a server's endpoint layout (query, update, Graph Store), its own union-default-graph
mechanism, how it wants credentials and which backend class handles its quirks:

========================================  ==========================================  ===========
``TASKKB_STORE``                          endpoints (query, update, graph store)      union
========================================  ==========================================  ===========
``oxigraph+http://host:7878``             ``/query``, ``/update``, ``/store``          ``union-default-graph``
``fuseki+http://host:3030/ds``            ``/ds/query``, ``/ds/update``, ``/ds/data``  ``urn:x-arq:UnionGraph``
``virtuoso+http://user:pw@host:8890``     ``/sparql``, ``/sparql-auth``,               the default graph
                                          ``/sparql-graph-crud-auth``
``sparql+http://host/path``               that URL for all, ``TASKKB_STORE_UPDATE``,   every graph listed
                                          ``TASKKB_STORE_GSP`` (none by default)
``http://host:7878`` (no profile)         as ``ontology.backends.remote.endpoints``    every graph listed
========================================  ==========================================  ===========

Credentials come from the URL's ``user:password@`` or the settings (``TASKKB_STORE_USER``,
``TASKKB_STORE_PASSWORD``, ``TASKKB_STORE_TOKEN``, ``TASKKB_STORE_AUTH``); they are sent to the update
and Graph Store endpoints only. ``TASKKB_STORE_UPDATE`` / ``TASKKB_STORE_GSP`` override any profile's
derived URLs.
"""

from __future__ import annotations

import urllib.parse
from dataclasses import dataclass

from ontology.backends.remote import Credentials, RemoteStore, endpoints
from ontology.settings import Settings

__all__ = ["PROFILES", "Profile", "is_remote", "open_remote", "profile"]

PROFILES = ("oxigraph", "fuseki", "virtuoso", "sparql")


@dataclass(frozen=True)
class Profile:
    """A parsed ``TASKKB_STORE`` remote spec: the server kind and what follows from it."""

    kind: str  #: oxigraph | fuseki | virtuoso | sparql | http (no profile given)
    query_url: str
    update_url: str
    gsp_url: str | None
    union: str  #: the union mode of :class:`ontology.backends.remote.RemoteStore`
    credentials: Credentials | None = None


def is_remote(spec: str | None) -> bool:
    """Whether a store spec names a SPARQL server (a profile or a plain http(s) URL).

    >>> is_remote("virtuoso+http://127.0.0.1:8890"), is_remote("/data/store"), is_remote("memory")
    (True, False, False)
    >>> is_remote("graphdb+http://127.0.0.1:7200")  # then refused by name, not opened as a directory
    True
    """
    if not spec:
        return False
    scheme = spec.split("://", 1)[0].lower() if "://" in spec else ""
    # any <name>+http(s): an unknown name is then refused by :func:`profile`, not taken for a directory
    return scheme in ("http", "https") or scheme.endswith(("+http", "+https"))


def _split(spec: str) -> tuple[str, str, str | None, str | None]:
    """(kind, URL without credentials, user, password) of a spec."""
    scheme, rest = spec.split("://", 1)
    kind, _, proto = scheme.lower().rpartition("+")
    if kind and kind not in PROFILES:
        raise ValueError(f"unknown store profile {kind!r} in {spec!r}: one of {', '.join(PROFILES)}")
    parts = urllib.parse.urlsplit(f"{proto}://{rest}")
    host = parts.hostname or ""
    netloc = host if ":" not in host else f"[{host}]"
    if parts.port:
        netloc += f":{parts.port}"
    url = urllib.parse.urlunsplit((parts.scheme, netloc, parts.path, parts.query, parts.fragment)).rstrip("/")
    user = urllib.parse.unquote(parts.username) if parts.username is not None else None
    password = urllib.parse.unquote(parts.password) if parts.password is not None else None
    return kind or "http", url, user, password


def profile(spec: str, settings: Settings | None = None) -> Profile:
    """The profile of a remote store spec (see the module docstring for the table).

    Parameters
    ----------
    spec : str
        ``<kind>+http(s)://[user:password@]host[:port][/path]`` or a plain ``http(s)://`` URL.
    settings : Settings, optional
        Overrides (``store_update``, ``store_gsp``) and credentials; default ``Settings()``.

    Returns
    -------
    Profile

    Raises
    ------
    ValueError
        An unknown profile name.

    Examples
    --------
    >>> p = profile("fuseki+http://127.0.0.1:3030/ds", Settings())
    >>> p.query_url, p.update_url, p.gsp_url, p.union
    ('http://127.0.0.1:3030/ds/query', 'http://127.0.0.1:3030/ds/update', 'http://127.0.0.1:3030/ds/data', 'jena')
    >>> p = profile("virtuoso+http://dba:pw@127.0.0.1:8890", Settings())
    >>> p.update_url, p.gsp_url, p.credentials.scheme
    ('http://127.0.0.1:8890/sparql-auth', 'http://127.0.0.1:8890/sparql-graph-crud-auth', 'digest')
    """
    settings = settings or Settings()
    kind, url, user, password = _split(spec)
    user = user if user is not None else settings.store_user
    password = password if password is not None else settings.store_password
    cred: Credentials | None = None
    if settings.store_token and (settings.store_auth in (None, "bearer")):
        cred = Credentials(token=settings.store_token, scheme="bearer")
    elif user is not None:
        cred = Credentials(user, password, scheme=settings.store_auth or ("digest" if kind == "virtuoso" else "basic"))
    gsp: str | None
    if kind == "oxigraph":
        base = url.removesuffix("/query")
        query, update, gsp, union = base + "/query", base + "/update", base + "/store", "oxigraph"
    elif kind == "fuseki":
        base = url
        for suffix in ("/query", "/sparql", "/update", "/data", "/get"):
            base = base.removesuffix(suffix)
        query, update, gsp, union = base + "/query", base + "/update", base + "/data", "jena"
    elif kind == "virtuoso":
        base = url.removesuffix("/sparql")
        auth = "-auth" if cred is not None else ""
        query, update, gsp, union = base + "/sparql", base + f"/sparql{auth}", base + f"/sparql-graph-crud{auth}", "native"
    elif kind == "sparql":
        query, update, gsp, union = url, url, None, "graphs"
    else:
        query, update, gsp = endpoints(url)
        union = "graphs"
    if settings.store_update:
        update = settings.store_update
    if settings.store_gsp:
        gsp = None if settings.store_gsp.lower() == "none" else settings.store_gsp
    return Profile(kind, query, update, gsp, union, cred)


def open_remote(spec: str, settings: Settings | None = None) -> RemoteStore:
    """The remote store for a spec: :class:`~ontology.backends.virtuoso.VirtuosoStore` for Virtuoso,
    :class:`~ontology.backends.remote.RemoteStore` otherwise (not probed: ``open_store`` does that).

    >>> open_remote("oxigraph+http://127.0.0.1:7878", Settings()).union
    'oxigraph'
    """
    settings = settings or Settings()
    p = profile(spec, settings)
    cls: type[RemoteStore] = RemoteStore
    if p.kind == "virtuoso":
        from ontology.backends.virtuoso import VirtuosoStore

        cls = VirtuosoStore
    return cls(p.query_url, p.update_url, p.gsp_url, timeout=settings.store_timeout, credentials=p.credentials,
               union=p.union)
