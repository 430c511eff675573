//! The help that teaches: the environment of the farm commands. Shown
//! after the options (`after_help`).

/// After the options of `ftw coordinator`.
pub(crate) const COORDINATOR: &str = "\
Environment:
  FTW_TOKEN         the client token: `ftw submit | watch | result | cancel | jobs`
                    and the dashboard must present it (unset: no token)
  FTW_WORKER_TOKEN  the worker token, required (and different) when FTW_TOKEN is
                    set: `ftw worker` must present it
  FTW_TLS_CERT      TLS certificate (PEM) for gRPC; with FTW_TLS_KEY, the key
  RUST_LOG          log filter (default: warn, and the line saying where it listens)";

/// After the options of `ftw worker`.
pub(crate) const WORKER: &str = "\
Environment:
  FTW_COORDINATOR   the coordinator when --coordinator is not given
  FTW_WORKER_TOKEN  the worker token the coordinator requires (not FTW_TOKEN, which
                    is the clients'); a missing or wrong one ends the worker with
                    exit status 2 and UNAUTHENTICATED
  FTW_TLS_CA        CA certificate (PEM) to trust for an https coordinator
  RUST_LOG          log filter (default: warn, and the line saying it connected)";

/// After the options of the farm's clients (`ftw submit` and the others).
pub(crate) const CLIENT: &str = "\
Environment:
  FTW_COORDINATOR   the coordinator when --coordinator is not given
  FTW_TOKEN         the client token the coordinator requires, if any
  FTW_TLS_CA        CA certificate (PEM) to trust for an https coordinator";
