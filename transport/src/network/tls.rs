//! TLS (QUIC's handshake) for a run's network leg: each run is its own certificate
//! authority.
//!
//! The learner's host keeps the authority's private key (in the run directory, the
//! caller's to store) and signs with it the certificate it presents for the name or
//! address in its endpoint; joiners trust the authority's certificate, which their ticket
//! carries, and check that the certificate names the host they connect to. Zenoh's QUIC
//! link also trusts the public Web PKI roots beside the ones it is given
//! (zenoh-link-commons's `quic/utils.rs`), which is why the name is checked: without it,
//! any publicly trusted certificate would pass for the learner.

use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};

use super::network_error;
use crate::TransportError;

/// A run's certificate authority: its key pair.
pub struct Authority {
    key: KeyPair,
}

impl std::fmt::Debug for Authority {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // A private key never reaches a log.
        f.debug_struct("Authority").finish_non_exhaustive()
    }
}

/// What an encrypted listener presents: its certificate, signed by the run's [`Authority`],
/// and the certificate's private key, both PEM.
pub struct ServerIdentity {
    /// The certificate, PEM.
    pub certificate: String,
    /// Its private key, PEM (PKCS #8).
    pub key: String,
}

impl std::fmt::Debug for ServerIdentity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ServerIdentity").field("certificate", &self.certificate).finish_non_exhaustive()
    }
}

impl Authority {
    /// A new authority with a fresh key (ECDSA P-256).
    ///
    /// # Errors
    /// If no key can be made.
    pub fn generate() -> Result<Self, TransportError> {
        Ok(Self { key: KeyPair::generate().map_err(network_error("making a TLS key"))? })
    }

    /// The authority whose key is `pem`, as [`Authority::key_pem`] wrote it.
    ///
    /// # Errors
    /// If `pem` is not a private key.
    pub fn from_key_pem(pem: &str) -> Result<Self, TransportError> {
        Ok(Self { key: KeyPair::from_pem(pem).map_err(network_error("reading the TLS authority's key"))? })
    }

    /// The private key, PEM: a secret.
    pub fn key_pem(&self) -> String {
        self.key.serialize_pem()
    }

    /// The authority's parameters. They depend on nothing but constants, so the issuer
    /// made from them and the key signs as the certificate joiners hold says: an authority
    /// read back from its key issues what the first one did.
    fn params() -> CertificateParams {
        let mut params = CertificateParams::default();
        params.distinguished_name.push(DnType::CommonName, "rlshape run authority");
        params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
        params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
        params
    }

    /// The authority's certificate, self-signed, PEM: what joiners trust.
    ///
    /// # Errors
    /// If it cannot be signed.
    pub fn certificate_pem(&self) -> Result<String, TransportError> {
        let certificate = Self::params()
            .self_signed(&self.key)
            .map_err(network_error("signing the TLS authority's certificate"))?;
        Ok(certificate.pem())
    }

    /// A certificate for a listener at `host` (a name or an IP address, as in its
    /// endpoint) with a fresh key, signed by this authority.
    ///
    /// # Errors
    /// If `host` cannot be named in a certificate, or signing fails.
    pub fn server_identity(&self, host: &str) -> Result<ServerIdentity, TransportError> {
        let mut params = CertificateParams::new(vec![host.to_owned()])
            .map_err(network_error(&format!("naming {host:?} in a TLS certificate")))?;
        params.distinguished_name.push(DnType::CommonName, host);
        params.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth];
        let key = KeyPair::generate().map_err(network_error("making a TLS key"))?;
        let issuer = Issuer::new(Self::params(), &self.key);
        let certificate =
            params.signed_by(&key, &issuer).map_err(network_error("signing the listener's certificate"))?;
        Ok(ServerIdentity { certificate: certificate.pem(), key: key.serialize_pem() })
    }
}

/// The `HOST:PORT` of a `PROTOCOL/HOST:PORT` endpoint.
pub fn endpoint_address(endpoint: &str) -> &str {
    endpoint.split_once('/').map_or(endpoint, |(_, address)| address)
}

/// The host of a `PROTOCOL/HOST:PORT` endpoint (an IPv6 address without its brackets).
///
/// # Errors
/// If the endpoint has no port.
pub fn endpoint_host(endpoint: &str) -> Result<&str, TransportError> {
    let address = endpoint_address(endpoint);
    let (host, _port) = address
        .rsplit_once(':')
        .ok_or_else(|| TransportError::Network(format!("the endpoint {endpoint:?} has no port")))?;
    Ok(host.trim_start_matches('[').trim_end_matches(']'))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_authority_read_back_from_its_key_issues_as_before() {
        let authority = Authority::generate().unwrap();
        let again = Authority::from_key_pem(&authority.key_pem()).unwrap();
        assert_eq!(again.key_pem(), authority.key_pem());
        assert!(authority.certificate_pem().unwrap().starts_with("-----BEGIN CERTIFICATE-----"));
        let identity = again.server_identity("127.0.0.1").unwrap();
        assert!(identity.key.starts_with("-----BEGIN PRIVATE KEY-----"), "{}", identity.key);
        assert!(!format!("{identity:?}").contains(&identity.key));
        assert!(!format!("{authority:?}").contains("PRIVATE"));
        assert!(Authority::from_key_pem("not a key").is_err());
    }

    #[test]
    fn an_endpoint_names_its_host() {
        assert_eq!(endpoint_host("quic/127.0.0.1:7447").unwrap(), "127.0.0.1");
        assert_eq!(endpoint_host("quic/[::1]:7447").unwrap(), "::1");
        assert_eq!(endpoint_host("quic/learner.lan:7447").unwrap(), "learner.lan");
        assert!(endpoint_host("quic/learner.lan").is_err());
    }
}
