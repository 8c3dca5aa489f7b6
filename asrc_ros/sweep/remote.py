"""
A remote sweep's connection: the ``--scheduler`` address checked, its TLS, the one-line refusals.

A Dask cluster's workers run whatever code a client sends them, so who may connect is the
whole of its security. ``tls://`` with certificates (:class:`distributed.Security`: the
client proves itself with a certificate the cluster's CA signed, and every byte is
encrypted) is the way to reach another host; plain ``tcp://`` to a host other than this one
only with ``--insecure``, and a warning. On loopback (``tcp://127.0.0.1``, ``localhost``,
``[::1]``) plain TCP stays allowed without a word: it does not leave this machine.
"""

from __future__ import annotations

import ipaddress
import os
import re
from dataclasses import dataclass
from urllib.parse import urlsplit

from ..core.params.errors import AsrcError

__all__ = ['SchedulerAddress', 'parse_scheduler', 'is_loopback', 'connection_security',
           'one_line']

SCHEMES = ('tls', 'tcp')


@dataclass(frozen=True)
class SchedulerAddress:
    """A checked ``--scheduler`` value: ``scheme://host:port``."""

    text: str
    scheme: str
    host: str
    port: int

    @property
    def url(self) -> str:
        """The address as Dask takes it."""
        host = f'[{self.host}]' if ':' in self.host else self.host
        return f'{self.scheme}://{host}:{self.port}'

    @property
    def loopback(self) -> bool:
        """Whether the scheduler is on this machine's loopback."""
        return is_loopback(self.host)


def is_loopback(host: str) -> bool:
    """Return whether ``host`` is a loopback address or ``localhost`` (no name is resolved)."""
    if host.lower().rstrip('.') in ('localhost', 'localhost.localdomain'):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def parse_scheduler(text: str) -> SchedulerAddress:
    """Check a ``--scheduler`` value: ``tls://HOST:PORT`` or ``tcp://HOST:PORT``, one line else."""
    what = f'--scheduler {text}'
    shape = 'give tls://HOST:PORT (or tcp://HOST:PORT)'
    if not text.strip() or any(c.isspace() for c in text):
        raise AsrcError(f'--scheduler {text!r}: not an address of a Dask scheduler; {shape}')
    url = text if '://' in text else f'tcp://{text}'       # as Dask reads a bare HOST:PORT
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError:
        raise AsrcError(f'{what}: the port must be a number in 1-65535; {shape}') from None
    scheme = parts.scheme.lower()
    if scheme not in SCHEMES:
        raise AsrcError(f'{what}: the protocol {scheme or "(none)"}:// is not supported here; '
                        f'{shape}')
    host = parts.hostname or ''
    if not host or not re.fullmatch(r'[A-Za-z0-9._:%-]+', host):
        raise AsrcError(f'{what}: no host in it; {shape}')
    if port is None or not 1 <= port <= 65535:
        raise AsrcError(f'{what}: the port must be a number in 1-65535; {shape}')
    if parts.path not in ('', '/') or parts.query or parts.fragment or parts.username:
        raise AsrcError(f'{what}: not an address of a Dask scheduler; {shape}')
    return SchedulerAddress(text, scheme, host, port)


def _readable(option: str, path: str) -> str:
    if not os.path.isfile(path):
        raise AsrcError(f'{option} {path}: no such file')
    try:
        with open(path, 'rb'):
            pass
    except OSError as exc:
        raise AsrcError(f'{option} {path}: cannot read ({exc.strerror})') from None
    return path


def connection_security(address: SchedulerAddress, *, ca: str | None = None,
                        cert: str | None = None, key: str | None = None,
                        insecure: bool = False):
    """
    Return the :class:`distributed.Security` for ``address`` (None for plain TCP) and a warning.

    ``tls://``: ``ca`` and ``cert`` (``key`` unless the certificate file holds it), or, none of
    them given, the Dask configuration's ``distributed.comm.tls`` (``ca-file``,
    ``client.cert``, ``client.key``). ``tcp://`` to another host: refused unless ``insecure``,
    then with a warning. Every refusal is an :class:`AsrcError` of one line.
    """
    given = [name for name, value in (('--tls-ca', ca), ('--tls-cert', cert), ('--tls-key', key))
             if value]
    if address.scheme == 'tcp':
        if given:
            raise AsrcError(f'{given[0]}: TLS needs a tls:// --scheduler, not '
                            f'{address.url}')
        if address.loopback:
            return None, ''
        if not insecure:
            raise AsrcError(f'--scheduler {address.text}: plain TCP to another host is '
                            'unauthenticated and unencrypted, and the workers run what they are '
                            'sent; use tls:// with --tls-ca/--tls-cert/--tls-key, or --insecure')
        return None, (f'--scheduler {address.url}: plain TCP (--insecure): anyone who reaches '
                      'it can run code on its workers and read the sweep')
    from distributed import Security
    if given:
        missing = [o for o, v in (('--tls-ca', ca), ('--tls-cert', cert)) if not v]
        if missing:
            raise AsrcError(f'--scheduler {address.text}: TLS needs {" and ".join(missing)} '
                            'too (the CA that signed the cluster\'s certificates, and this '
                            'client\'s certificate)')
        sec = Security(tls_ca_file=_readable('--tls-ca', ca),
                       tls_client_cert=_readable('--tls-cert', cert),
                       tls_client_key=_readable('--tls-key', key) if key else None,
                       require_encryption=True)
    else:
        sec = Security(require_encryption=True)         # the Dask configuration's, if any
        if not (sec.tls_ca_file and sec.tls_client_cert):
            raise AsrcError(f'--scheduler {address.text}: TLS needs --tls-ca and --tls-cert '
                            '(and --tls-key unless the certificate file holds it), or '
                            'distributed.comm.tls.ca-file and .client.cert in the Dask '
                            'configuration')
    try:
        sec.get_connection_args('client')               # loads the files: a bad one fails here
    except (OSError, ValueError) as exc:
        raise AsrcError(f'--scheduler {address.text}: cannot load the TLS files '
                        f'({one_line(exc)})') from None
    return sec, ''


def one_line(exc: BaseException) -> str:
    """Return an exception's message on one line (Dask's run over several)."""
    text = ' '.join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 300 else text[:297] + '...'
