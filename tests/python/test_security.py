"""TLS, mutual TLS and bearer tokens between voxelizer_client and a live voxelizer-server, with
certificates made here by openssl (a CA signing the server's certificate for 127.0.0.1 and
localhost and a client's; an unrelated CA for an impostor), as tests/e2e/security_e2e_test.sh
makes them."""

import subprocess
import sys
import unittest
from pathlib import Path

import grpc
import numpy as np

import voxelizer_client as vc
from live_server import ServerTestCase, data, local_voxels

GOOD_TOKEN = "second-token-abcdef"


def openssl(*args: str) -> None:
    subprocess.run(["openssl", *args], check=True, capture_output=True)


def make_pki(pki: Path) -> None:
    pki.mkdir()
    for ca in ("test-ca", "other-ca"):
        openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj",
                f"/CN={ca}", "-keyout", str(pki / f"{ca}.key"), "-out", str(pki / f"{ca}.pem"))
    for name, ca, extensions in [
            ("server", "test-ca", "subjectAltName=DNS:localhost,IP:127.0.0.1\n"
                                  "extendedKeyUsage=serverAuth\n"),
            ("client", "test-ca", "extendedKeyUsage=clientAuth\n"),
            ("impostor", "other-ca", "extendedKeyUsage=clientAuth\n")]:
        openssl("req", "-newkey", "rsa:2048", "-nodes", "-subj", f"/CN={name}", "-keyout",
                str(pki / f"{name}.key"), "-out", str(pki / f"{name}.csr"))
        (pki / f"{name}.ext").write_text(extensions)
        openssl("x509", "-req", "-in", str(pki / f"{name}.csr"), "-CA", str(pki / f"{ca}.pem"),
                "-CAkey", str(pki / f"{ca}.key"), "-CAcreateserial", "-days", "2", "-extfile",
                str(pki / f"{name}.ext"), "-out", str(pki / f"{name}.pem"))


class SecureServerTestCase(ServerTestCase):
    def call(self, **kwargs) -> vc.VoxelizeResult:
        return vc.voxelize(data("teapot.drc"), 24, target=self.server.target, timeout=30,
                           **kwargs)

    def assert_same_as_local(self, result: vc.VoxelizeResult) -> None:
        local, _ = local_voxels(data("teapot.drc"), self.work, "-r", "24")
        self.assertGreater(result.stats.solid_voxels, 0)
        np.testing.assert_array_equal(result.volume, local)

    def assert_refused(self, code: grpc.StatusCode, pattern: str = "", **kwargs) -> None:
        with self.assertRaisesRegex(vc.VoxelizerError, pattern) as caught:
            self.call(**kwargs)
        self.assertEqual(caught.exception.code, code)


class TlsAndToken(SecureServerTestCase):
    @classmethod
    def make_server_flags(cls) -> list[str]:
        cls.pki = cls.work / "pki"
        make_pki(cls.pki)
        tokens = cls.work / "tokens"
        tokens.write_text(f"# rotated monthly\nfirst-token-0123456789\n\n{GOOD_TOKEN}\n")
        return ["--tls-cert", str(cls.pki / "server.pem"), "--tls-key",
                str(cls.pki / "server.key"), "--auth-token-file", str(tokens)]

    def test_ca_path_and_listed_token_get_the_local_voxels(self):
        self.assert_same_as_local(self.call(root_certificates=self.pki / "test-ca.pem",
                                            token=GOOD_TOKEN))

    def test_ca_as_pem_bytes_and_a_localhost_name(self):
        result = self.call(root_certificates=(self.pki / "test-ca.pem").read_bytes(),
                           server_name="localhost", token=GOOD_TOKEN)
        self.assert_same_as_local(result)

    def test_a_wrong_token_is_unauthenticated(self):
        self.assert_refused(grpc.StatusCode.UNAUTHENTICATED, "not accepted",
                            root_certificates=self.pki / "test-ca.pem",
                            token=GOOD_TOKEN[:-1] + "X")

    def test_no_token_is_unauthenticated(self):
        self.assert_refused(grpc.StatusCode.UNAUTHENTICATED, "bearer token",
                            root_certificates=self.pki / "test-ca.pem")

    def test_plaintext_and_untrusted_ca_and_wrong_name_are_unavailable(self):
        self.assert_refused(grpc.StatusCode.UNAVAILABLE, token=GOOD_TOKEN)
        self.assert_refused(grpc.StatusCode.UNAVAILABLE, token=GOOD_TOKEN,
                            root_certificates=self.pki / "other-ca.pem")
        self.assert_refused(grpc.StatusCode.UNAVAILABLE, token=GOOD_TOKEN,
                            root_certificates=self.pki / "test-ca.pem",
                            server_name="voxelizer.example")

    def test_server_info_needs_the_token_too(self):
        ca = self.pki / "test-ca.pem"
        info = vc.server_info(self.server.target, root_certificates=ca, token=GOOD_TOKEN,
                              timeout=30)
        self.assertEqual(info.workers, 1)
        with self.assertRaises(vc.VoxelizerError) as caught:
            vc.server_info(self.server.target, root_certificates=ca, timeout=30)
        self.assertEqual(caught.exception.code, grpc.StatusCode.UNAUTHENTICATED)

    def test_cli_with_ca_and_token_file(self):
        good, bad = self.work / "good", self.work / "bad"
        good.write_text(f"{GOOD_TOKEN}\n")
        bad.write_text("second-token-abcdeX\n")
        out = self.work / "teapot.npy"
        common = [sys.executable, "-m", "voxelizer_client", str(data("teapot.drc")), "-r", "24",
                  "--server", self.server.target, "--tls-ca", str(self.pki / "test-ca.pem"),
                  "--quiet", "-o", str(out)]
        done = subprocess.run([*common, "--auth-token-file", str(good)], capture_output=True,
                              text=True, timeout=120)
        self.assertEqual(done.returncode, 0, done.stderr)
        local, _ = local_voxels(data("teapot.drc"), self.work, "-r", "24")
        np.testing.assert_array_equal(np.load(out), local.astype(np.uint8))
        done = subprocess.run([*common, "--auth-token-file", str(bad)], capture_output=True,
                              text=True, timeout=120)
        self.assertEqual(done.returncode, 1)
        self.assertIn("UNAUTHENTICATED", done.stderr)


class MutualTls(SecureServerTestCase):
    @classmethod
    def make_server_flags(cls) -> list[str]:
        cls.pki = cls.work / "pki"
        make_pki(cls.pki)
        return ["--tls-cert", str(cls.pki / "server.pem"), "--tls-key",
                str(cls.pki / "server.key"), "--tls-client-ca", str(cls.pki / "test-ca.pem")]

    def test_a_client_certificate_from_the_client_ca_is_accepted(self):
        result = self.call(root_certificates=self.pki / "test-ca.pem",
                           certificate_chain=self.pki / "client.pem",
                           private_key=self.pki / "client.key")
        self.assert_same_as_local(result)

    def test_no_certificate_or_another_cas_is_refused(self):
        self.assert_refused(grpc.StatusCode.UNAVAILABLE,
                            root_certificates=self.pki / "test-ca.pem")
        self.assert_refused(grpc.StatusCode.UNAVAILABLE,
                            root_certificates=self.pki / "test-ca.pem",
                            certificate_chain=self.pki / "impostor.pem",
                            private_key=self.pki / "impostor.key")

    def test_a_certificate_without_its_key_is_a_value_error(self):
        with self.assertRaisesRegex(ValueError, "go together"):
            self.call(root_certificates=self.pki / "test-ca.pem",
                      certificate_chain=self.pki / "client.pem")


if __name__ == "__main__":
    unittest.main()
