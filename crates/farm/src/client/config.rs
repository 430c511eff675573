//! Where the coordinator is and how to reach it ([`ClientConfig`]): the
//! address, the token and the TLS settings, and the connection they give,
//! for the typed client and the workers.

use super::error::ClientError;
use crate::auth::AddToken;
use crate::proto::job_service_client::JobServiceClient;
use std::path::PathBuf;
use std::time::Duration;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::{Channel, ClientTlsConfig, Endpoint};

/// Where the coordinator is and how to talk to it.
#[derive(Debug, Clone)]
pub struct ClientConfig {
    /// `http://host:port` or `https://host:port`.
    pub coordinator: String,
    /// The shared token (`FTW_TOKEN`), if the coordinator requires one.
    pub token: Option<String>,
    /// A CA certificate (PEM) to trust for an `https` coordinator (`FTW_TLS_CA`).
    pub tls_ca: Option<PathBuf>,
}

/// The default coordinator address.
pub const DEFAULT_COORDINATOR: &str = "http://127.0.0.1:50051";

impl ClientConfig {
    /// The settings from `--coordinator` (else `FTW_COORDINATOR`, else the
    /// default), `FTW_TOKEN` and `FTW_TLS_CA`.
    pub fn from_env(coordinator: Option<String>) -> ClientConfig {
        let env = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        ClientConfig {
            coordinator: coordinator
                .or_else(|| env("FTW_COORDINATOR"))
                .unwrap_or_else(|| DEFAULT_COORDINATOR.to_string()),
            token: env("FTW_TOKEN"),
            tls_ca: env("FTW_TLS_CA").map(PathBuf::from),
        }
    }

    /// The addresses `coordinator` names: one, or several separated by
    /// commas (coordinators on one PostgreSQL database, of which only the
    /// leader listens: the first that answers is the one to talk to).
    pub fn addresses(&self) -> Vec<&str> {
        self.coordinator
            .split(',')
            .map(str::trim)
            .filter(|a| !a.is_empty())
            .collect()
    }

    /// The endpoint of the first address (not yet connected); errors name
    /// the setting.
    pub fn endpoint(&self) -> Result<Endpoint, ClientError> {
        let first = self.addresses().first().copied().unwrap_or("").to_string();
        self.endpoint_for(&first)
    }

    /// The endpoint of one address.
    fn endpoint_for(&self, url: &str) -> Result<Endpoint, ClientError> {
        let url = &url.to_string();
        if !(url.starts_with("http://") || url.starts_with("https://")) {
            return Err(ClientError::Scheme(url.clone()));
        }
        let mut endpoint = Endpoint::from_shared(url.clone())
            .map_err(|error| ClientError::Address {
                url: url.clone(),
                error,
            })?
            .connect_timeout(Duration::from_secs(5))
            .tcp_nodelay(true)
            .http2_keep_alive_interval(Duration::from_secs(10))
            .keep_alive_timeout(Duration::from_secs(20));
        if url.starts_with("https://") {
            let ca = self.tls_ca.as_ref().ok_or(ClientError::NoCa)?;
            let pem = std::fs::read(ca).map_err(|error| ClientError::ReadCa {
                path: ca.clone(),
                error,
            })?;
            endpoint = endpoint
                .tls_config(
                    ClientTlsConfig::new()
                        .ca_certificate(tonic::transport::Certificate::from_pem(pem)),
                )
                .map_err(ClientError::Tls)?;
        }
        Ok(endpoint)
    }

    /// A connected channel: to the first of the addresses that answers, in
    /// their order (every one is checked first, so a mistyped one is an
    /// error even when an earlier one answers).
    pub async fn channel(&self) -> Result<Channel, ClientError> {
        let addresses = self.addresses();
        if addresses.is_empty() {
            return Err(ClientError::Scheme(self.coordinator.clone()));
        }
        let endpoints = addresses
            .iter()
            .map(|a| self.endpoint_for(a).map(|e| (*a, e)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut last = None;
        for (url, endpoint) in endpoints {
            match endpoint.connect().await {
                Ok(channel) => return Ok(channel),
                Err(error) => {
                    last = Some(ClientError::Unreachable {
                        coordinator: url.to_string(),
                        error,
                    })
                }
            }
        }
        Err(last.expect("at least one address was tried"))
    }

    /// The token interceptor.
    pub fn interceptor(&self) -> Result<AddToken, ClientError> {
        Ok(AddToken::new(self.token.as_deref())?)
    }

    /// The raw `JobService` stub, for tools and tests that speak the wire
    /// themselves (an unknown enum value, a deadline header); everything
    /// else uses [`super::FarmClient`].
    pub async fn jobs(&self) -> Result<JobClient, ClientError> {
        let channel = self.channel().await?;
        Ok(
            JobServiceClient::with_interceptor(channel, self.interceptor()?)
                .max_decoding_message_size(crate::protocol::MAX_MESSAGE_BYTES),
        )
    }

    /// True when the coordinator's gRPC health service reports SERVING.
    pub async fn healthy(&self) -> Result<bool, ClientError> {
        let channel = self.channel().await?;
        let mut health = tonic_health::pb::health_client::HealthClient::new(channel);
        let reply = health
            .check(tonic_health::pb::HealthCheckRequest {
                service: String::new(),
            })
            .await?;
        Ok(reply.into_inner().status
            == tonic_health::pb::health_check_response::ServingStatus::Serving as i32)
    }
}

/// A `JobService` client with the token interceptor.
pub type JobClient = JobServiceClient<InterceptedService<Channel, AddToken>>;
