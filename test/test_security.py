"""
Where the package listens, and who may drive a remote sweep (docs/security.md).

A socket audit: every long-lived command's process tree (the nodes, composed, the recorder,
the player, the live view's WebSocket server, a sweep's local Dask cluster) binds nothing off
loopback under the localhost set-up, and the audit sees what rmw_fastrtps's own LOCALHOST
binds. Remote sweeps over TLS: a real scheduler and two workers with certificates made here,
the rows equal to the local ones, a worker killed mid-sweep losing nothing, clients without
the right certificate refused; a ``--scheduler`` that is malformed, unreachable, plain TCP
to another host, or no scheduler at all, in one line, and nothing written. Every address here
is on loopback.
"""

from __future__ import annotations

import datetime
import ipaddress
import json
import os
import signal
import socket
import ssl
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil
import pyarrow.parquet as pq
import pytest

from asrc_ros.dds import PROFILE_VAR, RANGE, localhost_profile, profile_path
from asrc_ros.processes import stop
from asrc_ros.sweep.remote import connection_security, parse_scheduler

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]
SWEEP = ('--params-file', 'asrc1', '--grid', 'asrc.varpi=0.1,0.3,0.5', '--monte-carlo', '8',
         '--perturb', 'pioneer3.base_mass=20%', '--duration', '1', '--seed', '5')


# -- the socket audit ---------------------------------------------------------------------------

def _off_loopback(ip: str) -> bool:
    address = ipaddress.ip_address(ip.split('%')[0])
    mapped = getattr(address, 'ipv4_mapped', None)
    return not (mapped or address).is_loopback


def _sockets(pid: int) -> set[tuple[str, str, int]]:
    """Every inet socket of the process tree of ``pid``: (udp | tcp, local address, port)."""
    try:
        root = psutil.Process(pid)
        procs = [root, *root.children(recursive=True)]
    except psutil.NoSuchProcess:
        return set()
    found = set()
    for proc in procs:
        try:
            for c in proc.net_connections(kind='inet'):
                if c.laddr:
                    kind = 'tcp' if c.type == socket.SOCK_STREAM else 'udp'
                    found.add((kind, c.laddr.ip, c.laddr.port))
        except psutil.Error:
            pass
    return found


class Audit:
    """The sockets of several commands, sampled together over a while."""

    def __init__(self) -> None:
        self.procs: dict[str, subprocess.Popen] = {}
        self.seen: dict[str, set] = {}

    def add(self, name: str, proc: subprocess.Popen) -> None:
        self.procs[name] = proc
        self.seen[name] = set()

    def sample(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            for name, proc in self.procs.items():
                self.seen[name] |= _sockets(proc.pid)
            time.sleep(0.5)

    def off_loopback(self, name: str) -> list:
        return sorted(s for s in self.seen[name] if _off_loopback(s[1]))


def _spawn(cmd, env, log: Path) -> subprocess.Popen:
    return subprocess.Popen(cmd, env=env, stdout=open(log, 'w'), stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL)


def _stop(procs, grace: float = 5.0) -> None:
    stop(procs, grace, signal.SIGTERM)


RCLPY_NODE = ('import rclpy, time\nrclpy.init()\nnode = rclpy.create_node("plain")\n'
              'sub = node.create_subscription(__import__("std_msgs.msg").msg.String, "x", '
              'print, 1)\ntime.sleep(60)\n')


def test_every_long_lived_command_binds_loopback_alone(ros, tmp_path):
    """The nodes (as processes and composed), recorder, player, live view, a sweep's cluster."""
    from rosutil import Loop, RosSession
    assert os.environ[PROFILE_VAR] == str(profile_path())       # the harness has it too
    assert ros.env[RANGE] == 'SYSTEM_DEFAULT' and ros.env[PROFILE_VAR] == str(profile_path())
    audit, others = Audit(), []
    recorder = ros.launch('asrc_ros.nodes.recorder', {'asrc_recorder': {
        'bag': str(tmp_path / 'bag')}})
    audit.add('asrc_recorder', recorder)
    loop = Loop(ros, simulator={'wait_for_subscribers': 2})
    audit.add('asrc_simulator', loop.start_simulator())
    audit.add('asrc_controller', loop.start_controller())

    def domain_env() -> dict:
        return dict(ros.env, ROS_DOMAIN_ID=str(RosSession.next_domain()))
    for name, cmd in (
            ('asrc_composed', [sys.executable, '-m', 'asrc_ros.nodes.composed']),
            ('asrc_player', [sys.executable, '-m', 'asrc_ros.cli.player',
                             str(ROOT / 'bags' / 'paper' / 'asrc1_varpi0.5'), '--loop']),
            ('asrc_live', [sys.executable, '-m', 'asrc_ros.nodes.live', '--ros-args', '-p',
                           'port:=0']),
            ('asrc_sweep', [str(BIN / 'asrc_sweep'), '--params-file', 'asrc1',
                            '--monte-carlo', '2000', '--perturb', 'pioneer3.base_mass=20%',
                            '--duration', '300', '--workers', '2', '--no-series',
                            '--out', str(tmp_path / 'sweep')])):
        others.append(_spawn(cmd, domain_env(), tmp_path / f'{name}.log'))
        audit.add(name, others[-1])
    # the control: a plain rclpy node with rmw_fastrtps's own LOCALHOST (no profile)
    plain = {k: v for k, v in domain_env().items() if k != PROFILE_VAR}
    plain[RANGE] = 'LOCALHOST'
    others.append(_spawn([sys.executable, '-c', RCLPY_NODE], plain, tmp_path / 'plain.log'))
    audit.add('rmw LOCALHOST', others[-1])
    try:
        # the nodes still find each other under the profile: the loop runs, the monitor here
        # (this process, the profile too) sees it, and the recorder writes
        ros.spin_until(lambda: loop.states and loop.joints and loop.torques, 30.0,
                       'the loop to run under the localhost profile')
        deadline = time.monotonic() + 30
        while not (tmp_path / 'sweep' / 'parts').is_dir() and time.monotonic() < deadline:
            audit.sample(0.5)                  # the cluster starts after the sweep's preflight
        audit.sample(2.0)
        for name, proc in audit.procs.items():
            assert proc.poll() is None, f'{name} exited with {proc.returncode}'
        report = {name: (len(audit.seen[name]), len(audit.off_loopback(name)))
                  for name in audit.procs}
        print('sockets (all, off loopback):', report)
        assert audit.off_loopback('rmw LOCALHOST'), report     # the audit sees them
        for name in audit.procs:
            if name != 'rmw LOCALHOST':
                assert audit.seen[name], f'{name}: no socket seen: {report}'
                assert not audit.off_loopback(name), (name, audit.off_loopback(name))
        assert any(p == 'tcp' for p, _, _ in audit.seen['asrc_sweep'])   # its cluster's
        assert any(p == 'tcp' for p, _, _ in audit.seen['asrc_live'])    # its WebSocket server
    finally:
        _stop(others)


@pytest.mark.parametrize('env, applied, expected', [
    ({RANGE: 'LOCALHOST'}, True, {RANGE: 'SYSTEM_DEFAULT', PROFILE_VAR: 'ours'}),
    ({RANGE: 'SUBNET'}, False, {RANGE: 'SUBNET'}),
    ({RANGE: 'SUBNET', PROFILE_VAR: 'ours'}, False, {RANGE: 'SUBNET'}),   # inherited
    ({RANGE: 'SYSTEM_DEFAULT', PROFILE_VAR: 'ours'}, True,               # set up already
     {RANGE: 'SYSTEM_DEFAULT', PROFILE_VAR: 'ours'}),
    ({RANGE: 'LOCALHOST', PROFILE_VAR: '/mine.xml'}, False,             # the user's own
     {RANGE: 'LOCALHOST', PROFILE_VAR: '/mine.xml'}),
    ({RANGE: 'LOCALHOST', 'ROS_STATIC_PEERS': '10.1.1.2'}, False,
     {RANGE: 'LOCALHOST', 'ROS_STATIC_PEERS': '10.1.1.2'}),
    ({RANGE: 'SYSTEM_DEFAULT', PROFILE_VAR: 'ours', 'ROS_STATIC_PEERS': '10.1.1.2'}, False,
     {RANGE: 'LOCALHOST', 'ROS_STATIC_PEERS': '10.1.1.2'}),
    ({RANGE: 'LOCALHOST', 'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}, False,
     {RANGE: 'LOCALHOST', 'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}),
])
def test_the_profile_applies_only_where_the_range_is_localhost(env, applied, expected):
    ours = str(profile_path())
    env = {k: ours if v == 'ours' else v for k, v in env.items()}
    assert localhost_profile(env) is applied
    assert env == {k: ours if v == 'ours' else v for k, v in expected.items()}


# -- remote sweeps over TLS ---------------------------------------------------------------------

def _pki(folder: Path, ca_name: str) -> Path:
    """A CA and two certificates it signed (``cluster``, ``client``), as PEM files."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID
    folder.mkdir(parents=True)
    now = datetime.datetime.now(datetime.timezone.utc)

    def name(cn):
        return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])

    def cert(subject, key, issuer, issuer_key, ca):
        builder = (x509.CertificateBuilder().subject_name(name(subject))
                   .issuer_name(name(issuer)).public_key(key.public_key())
                   .serial_number(x509.random_serial_number())
                   .not_valid_before(now - datetime.timedelta(minutes=5))
                   .not_valid_after(now + datetime.timedelta(hours=2))
                   .add_extension(x509.BasicConstraints(ca=ca, path_length=None), critical=True))
        if not ca:
            builder = builder.add_extension(x509.SubjectAlternativeName([
                x509.DNSName('localhost'), x509.IPAddress(ipaddress.ip_address('127.0.0.1'))]),
                critical=False)
        return builder.sign(issuer_key, hashes.SHA256())

    def write(stem, key, crt):
        (folder / f'{stem}.pem').write_bytes(crt.public_bytes(serialization.Encoding.PEM))
        if key is not None:
            (folder / f'{stem}.key').write_bytes(key.private_bytes(
                serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                serialization.NoEncryption()))
    ca_key = ec.generate_private_key(ec.SECP256R1())
    write('ca', None, cert(ca_name, ca_key, ca_name, ca_key, True))
    for who in ('cluster', 'client'):
        key = ec.generate_private_key(ec.SECP256R1())
        write(who, key, cert(f'asrc {who}', key, ca_name, ca_key, False))
    return folder


def _tls(folder: Path, who: str = 'client', ca: Path | None = None) -> list[str]:
    return ['--tls-ca', str((ca or folder) / 'ca.pem'), '--tls-cert',
            str(folder / f'{who}.pem'), '--tls-key', str(folder / f'{who}.key')]


@pytest.fixture(scope='module')
def pki(tmp_path_factory):
    """The cluster's CA and certificates, and a rogue CA's."""
    root = tmp_path_factory.mktemp('pki')
    return _pki(root / 'good', 'asrc test CA'), _pki(root / 'rogue', 'rogue CA')


@pytest.fixture(scope='module')
def tls_cluster(pki, tmp_path_factory):
    """A ``dask scheduler`` and two ``dask worker`` processes over TLS on loopback."""
    good, _ = pki
    tmp = tmp_path_factory.mktemp('cluster')
    files = ['--tls-ca-file', str(good / 'ca.pem'), '--tls-cert', str(good / 'cluster.pem'),
             '--tls-key', str(good / 'cluster.key')]
    sched_file = tmp / 'scheduler.json'
    http = ['--no-dashboard', '--dashboard-address', '127.0.0.1:0']   # plain HTTP: loopback
    procs = [_spawn([str(BIN / 'dask'), 'scheduler', '--protocol', 'tls', '--host', '127.0.0.1',
                     '--port', '0', *http, '--scheduler-file', str(sched_file),
                     *files], os.environ, tmp / 'scheduler.log')]
    try:
        deadline = time.monotonic() + 30
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        address = json.loads(sched_file.read_text())['address']
        assert address.startswith('tls://127.0.0.1:'), address
        for i in range(2):
            procs.append(_spawn([str(BIN / 'dask'), 'worker', address, '--nthreads', '1',
                                 '--no-nanny', *http, '--host', '127.0.0.1',
                                 *files], os.environ, tmp / f'worker{i}.log'))
        yield address, procs
    finally:
        _stop(procs, grace=1.0)


def _sweep(capsys, *args) -> tuple[int, str, str]:
    """Run ``asrc_sweep`` in this process: the exit code, stdout and stderr."""
    from asrc_ros.cli import sweep
    code = sweep.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _rows(out: Path) -> dict:
    return {r['run']: r for r in pq.read_table(out / 'runs.parquet').to_pylist()}


def _wait_for_workers(address: str, pki, n: int) -> None:
    from distributed import Client, Security
    good, _ = pki
    sec = Security(tls_ca_file=str(good / 'ca.pem'), tls_client_cert=str(good / 'client.pem'),
                   tls_client_key=str(good / 'client.key'), require_encryption=True)
    with Client(address, security=sec, timeout='20s') as client:
        client.wait_for_workers(n, timeout=30)


def test_a_tls_cluster_gives_the_local_rows_and_a_killed_worker_loses_nothing(
        tls_cluster, pki, tmp_path, capsys):
    address, procs = tls_cluster
    good, _ = pki
    _wait_for_workers(address, pki, 2)
    out = tmp_path / 'tls'
    sweep = subprocess.Popen([str(BIN / 'asrc_sweep'), *SWEEP, '--scheduler', address,
                              *_tls(good), '--chunk', '1', '--out', str(out), '--json'],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen: set = set()

    def kill_one_worker_mid_sweep():
        deadline = time.monotonic() + 60
        while len(list((out / 'parts').glob('*.parquet'))) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        seen.update(*(_sockets(p.pid) for p in procs))
        procs[1].kill()
    killer = threading.Thread(target=kill_one_worker_mid_sweep)
    killer.start()
    ref = tmp_path / 'local'                         # meanwhile, the same sweep here
    code, _, err = _sweep(capsys, *SWEEP, '--workers', '0', '--out', ref, '--json')
    assert code == 0, err
    stdout, stderr = sweep.communicate(timeout=120)
    killer.join()
    assert procs[1].poll() is not None and len(list((out / 'parts').glob('*'))) == 48
    assert sweep.returncode == 0, stderr
    assert 'asrc_sweep: warning' not in stderr, stderr   # TLS: no warning of ours
    assert json.loads(stdout)['done'] == 24
    rows, ref_rows = _rows(out), _rows(ref)
    assert sorted(rows) == sorted(ref_rows) == list(range(24))
    for run, row in rows.items():
        for key, value in ref_rows[run].items():
            if key != 'wall_s':
                assert row[key] == value, (run, key)
    assert seen and not [s for s in seen if _off_loopback(s[1])], seen


def test_clients_without_the_clusters_certificate_are_refused(tls_cluster, pki, tmp_path,
                                                              capsys):
    address, _ = tls_cluster
    good, rogue = pki
    host, port = address[len('tls://'):].rsplit(':', 1)
    for args, message in (
            (_tls(rogue, ca=good), 'the TLS handshake failed'),   # a cert of another CA
            (_tls(good, ca=rogue), 'the TLS handshake failed'),   # the cluster's not trusted
            ((), 'TLS needs --tls-ca and --tls-cert')):
        out = tmp_path / f'out{len(list(tmp_path.iterdir()))}'
        code, _, err = _sweep(capsys, *SWEEP, '--scheduler', address, *args,
                              '--scheduler-timeout', '5', '--out', out)
        assert code == 2, err
        assert err.count('\n') == 1 and message in err, err
        assert err.startswith(f'asrc_sweep: error: --scheduler {address}')
        assert not out.exists()                          # nothing written
    out = tmp_path / 'plain'                             # plain TCP at the TLS port
    code, _, err = _sweep(capsys, *SWEEP, '--scheduler', f'tcp://{host}:{port}',
                          '--scheduler-timeout', '5', '--out', out)
    assert code == 2 and err.count('\n') == 1, err
    assert 'cannot reach the Dask scheduler' in err and not out.exists()
    # below Dask: a TLS client with the CA but no certificate of its own gets no byte
    ctx = ssl.create_default_context(cafile=str(good / 'ca.pem'))
    ctx.check_hostname = False
    with socket.create_connection((host, int(port)), timeout=10) as raw:
        with pytest.raises((ssl.SSLError, ConnectionError)):
            with ctx.wrap_socket(raw) as tls:
                assert tls.recv(1) == b''               # closed, if not refused outright
                raise ConnectionError('closed')


def _garbage_server() -> tuple[int, threading.Event]:
    """A TCP server on loopback that answers every connection with bytes no Dask sends."""
    srv = socket.socket()
    srv.bind(('127.0.0.1', 0))
    srv.listen()
    stop = threading.Event()

    def serve():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except OSError:
                continue
            with conn:
                conn.sendall(b'\xff' * 64)
                time.sleep(0.5)
        srv.close()
    threading.Thread(target=serve, daemon=True).start()
    return srv.getsockname()[1], stop


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


@pytest.mark.parametrize('scheduler, extra, message', [
    ('tls//127.0.0.1:8786', (), 'the port must be a number'),
    ('tls://127.0.0.1', (), 'the port must be a number in 1-65535'),
    ('tls://127.0.0.1:99999', (), 'the port must be a number in 1-65535'),
    ('tls://:8786', (), 'no host in it'),
    ('ws://127.0.0.1:8786', (), 'the protocol ws:// is not supported'),
    ('tls://127.0.0.1:8786/x', (), 'not an address of a Dask scheduler'),
    ('tcp://10.0.0.5:8786', (), 'plain TCP to another host is unauthenticated'),
    ('tcp://[fd00::5]:8786', (), 'plain TCP to another host'),
    ('tcp://127.0.0.1:8786', ('--tls-ca', 'ca.pem'), '--tls-ca: TLS needs a tls://'),
    ('tls://127.0.0.1:8786', ('--tls-ca', 'nosuch.pem', '--tls-cert', 'nosuch.pem'),
     '--tls-ca nosuch.pem: no such file'),
    ('tls://127.0.0.1:FREE', 'good', 'cannot reach the Dask scheduler'),
    ('tcp://127.0.0.1:FREE', (), 'cannot reach the Dask scheduler'),
    ('tcp://localhost:GARBAGE', (), 'cannot reach the Dask scheduler'),
])
def test_a_bad_scheduler_is_one_line_naming_it_and_nothing_is_written(
        tmp_path, pki, capsys, monkeypatch, scheduler, extra, message):
    from asrc_ros.cli import sweep
    stop = None
    if scheduler.endswith('GARBAGE'):
        port, stop = _garbage_server()
        scheduler = scheduler.replace('GARBAGE', str(port))
    scheduler = scheduler.replace('FREE', str(_free_port()))
    extra = _tls(pki[0]) if extra == 'good' else extra
    out = tmp_path / 'out'
    monkeypatch.chdir(tmp_path)
    try:
        code = sweep.main(['--params-file', 'asrc1', '--duration', '0.2', '--scheduler',
                           scheduler, *extra, '--scheduler-timeout', '2', '--out', str(out)])
    finally:
        if stop is not None:
            stop.set()
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count('\n') == 1 and message in err, err
    assert err.startswith('asrc_sweep: error: ')
    assert f'--scheduler {scheduler}' in err or '--tls-ca' in err      # names it
    assert not out.exists()


def test_plain_tcp_to_another_host_needs_insecure_and_warns(pki):
    loop = parse_scheduler('tcp://127.0.0.1:8786')
    assert connection_security(loop) == (None, '')         # loopback: allowed, no warning
    far = parse_scheduler('10.0.0.5:8786')                  # a bare HOST:PORT is tcp://
    assert far.url == 'tcp://10.0.0.5:8786' and not far.loopback
    sec, warning = connection_security(far, insecure=True)
    assert sec is None and 'plain TCP (--insecure)' in warning and '\n' not in warning
    sec, warning = connection_security(parse_scheduler('tls://10.0.0.5:8786'),
                                       **dict(zip(('ca', 'cert', 'key'), _tls(pki[0])[1::2])))
    assert warning == '' and sec.require_encryption and sec.tls_client_cert.endswith(
        'client.pem')
