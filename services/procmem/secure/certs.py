"""A private certificate authority and one certificate per identity (``procmem certs DIR``).

The CA signs every certificate; the router's also serves TLS, so its subject alternative names
must hold every name and address clients connect to (Zenoh checks them, ``verify_name_on_connect``).
The common name of a client certificate is its identity: the router's access control matches on it.
Keys are ECDSA P-256, written as PKCS#8 PEM readable by the owner only.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from procmem.errors import ConfigError, InputError

CA_NAME = "procmem CA"
CA_FILE, CA_KEY_FILE = "ca.pem", "ca.key"
DEFAULT_DAYS = 730
CA_DAYS_MARGIN = 365
"""The CA outlives the certificates it signs by this many days."""
KEY_MODE = 0o600


@dataclass(frozen=True, slots=True)
class Issued:
    """Where one identity's certificate and key are."""

    identity: str
    cert: Path
    key: Path


def cert_path(folder: Path, identity: str) -> Path:
    return folder / f"{identity}.pem"


def key_path(folder: Path, identity: str) -> Path:
    return folder / f"{identity}.key"


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    data = key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, KEY_MODE)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _write_cert(path: Path, cert: x509.Certificate) -> None:
    path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))


def _name(common_name: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name)])


def _now() -> datetime.datetime:
    return datetime.datetime.now(datetime.UTC).replace(microsecond=0)


class Authority:
    """The CA of one deployment folder: loaded if it exists, made otherwise."""

    def __init__(self, folder: Path, days: int = DEFAULT_DAYS) -> None:
        if days < 1:
            raise ConfigError("--days", days, "must be at least 1")
        self.folder, self.days = folder, days
        ca_cert, ca_key = folder / CA_FILE, folder / CA_KEY_FILE
        if ca_cert.exists() != ca_key.exists():
            raise InputError(f"{folder}: has only one of {CA_FILE} and {CA_KEY_FILE}")
        if ca_cert.exists():
            try:
                self.cert = x509.load_pem_x509_certificate(ca_cert.read_bytes())
                key = serialization.load_pem_private_key(ca_key.read_bytes(), password=None)
            except ValueError:
                raise InputError(f"{ca_cert}, {ca_key}: not a PEM certificate and key") from None
            if not isinstance(key, ec.EllipticCurvePrivateKey):
                raise InputError(f"{ca_key}: not an ECDSA key written by procmem certs")
            self.key = key
            self.created = False
            return
        folder.mkdir(parents=True, exist_ok=True)
        self.key = ec.generate_private_key(ec.SECP256R1())
        start = _now()
        self.cert = (
            x509.CertificateBuilder()
            .subject_name(_name(CA_NAME))
            .issuer_name(_name(CA_NAME))
            .public_key(self.key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(start)
            .not_valid_after(start + datetime.timedelta(days=days + CA_DAYS_MARGIN))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(
                x509.KeyUsage(
                    digital_signature=False,
                    content_commitment=False,
                    key_encipherment=False,
                    data_encipherment=False,
                    key_agreement=False,
                    key_cert_sign=True,
                    crl_sign=True,
                    encipher_only=False,
                    decipher_only=False,
                ),
                critical=True,
            )
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(self.key.public_key()), critical=False)
            .sign(self.key, hashes.SHA256())
        )
        _write_key(ca_key, self.key)
        _write_cert(ca_cert, self.cert)
        self.created = True

    def issue(self, identity: str, hosts: tuple[str, ...] = (), *, server: bool = False) -> Issued:
        """A certificate with common name ``identity`` (a server one names ``hosts`` too)."""
        key = ec.generate_private_key(ec.SECP256R1())
        start = _now()
        usages = [ExtendedKeyUsageOID.CLIENT_AUTH] + ([ExtendedKeyUsageOID.SERVER_AUTH] if server else [])
        builder = (
            x509.CertificateBuilder()
            .subject_name(_name(identity))
            .issuer_name(self.cert.subject)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(start)
            .not_valid_after(start + datetime.timedelta(days=self.days))
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(
                x509.KeyUsage(
                    digital_signature=True,
                    content_commitment=False,
                    key_encipherment=False,
                    data_encipherment=False,
                    key_agreement=False,
                    key_cert_sign=False,
                    crl_sign=False,
                    encipher_only=False,
                    decipher_only=False,
                ),
                critical=True,
            )
            .add_extension(x509.ExtendedKeyUsage(usages), critical=False)
            .add_extension(
                x509.AuthorityKeyIdentifier.from_issuer_public_key(self.key.public_key()), critical=False
            )
        )
        if hosts:
            builder = builder.add_extension(x509.SubjectAlternativeName(_alt_names(hosts)), critical=False)
        cert = builder.sign(self.key, hashes.SHA256())
        issued = Issued(identity, cert_path(self.folder, identity), key_path(self.folder, identity))
        _write_key(issued.key, key)
        _write_cert(issued.cert, cert)
        return issued


def _alt_names(hosts: tuple[str, ...]) -> list[x509.GeneralName]:
    names: list[x509.GeneralName] = []
    for host in hosts:
        try:
            names.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            names.append(x509.DNSName(host))
    return names


def common_name(path: Path) -> str:
    """The common name of the certificate at ``path`` (what the router's ACL sees)."""
    cert = x509.load_pem_x509_certificate(path.read_bytes())
    return str(cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value)
