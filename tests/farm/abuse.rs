//! The coordinator against a careless or hostile client (issue 15): requests
//! that crashed, fooled or exhausted it before, each answered now with the
//! right status code while the coordinator keeps serving.

use super::*;

/// A job or robot file and its format, sent as `SubmitJob` or `Evaluate`.
fn submit(farm: &Farm, spec: &str, format: i32) -> Result<proto::Job, tonic::Status> {
    let config = farm.client();
    let spec = spec.to_string();
    rt().block_on(async move {
        config
            .jobs()
            .await
            .unwrap()
            .submit_job(proto::SubmitJobRequest { spec, format })
            .await
            .map(|r| r.into_inner())
    })
}

fn evaluate(farm: &Farm, spec: &str) -> Result<proto::EvaluateResponse, tonic::Status> {
    let config = farm.client();
    let spec = spec.to_string();
    rt().block_on(async move {
        config
            .jobs()
            .await
            .unwrap()
            .evaluate(proto::EvaluateRequest {
                spec,
                format: proto::SpecFormat::Toml as i32,
            })
            .await
            .map(|r| r.into_inner())
    })
}

fn invalid(result: Result<impl std::fmt::Debug, tonic::Status>, names: &[&str]) {
    let e = result.expect_err("refused");
    assert_eq!(e.code(), tonic::Code::InvalidArgument, "{e:?}");
    for n in names {
        assert!(e.message().contains(n), "{n:?} not in {:?}", e.message());
    }
}

/// A population of a billion was accepted, and its job thread aborted the
/// coordinator (18 GB), at every restart since the job was stored.
#[test]
fn jobs_that_can_never_run_are_refused_naming_the_field_and_the_bound() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let spec = std::fs::read_to_string(quick_job_file()).unwrap();
    let toml = proto::SpecFormat::Toml as i32;
    invalid(
        submit(
            &farm,
            &spec.replace("population = 40", "population = 1000000000"),
            toml,
        ),
        &["ga.population", "at most 20000"],
    );
    invalid(
        submit(
            &farm,
            &spec.replace("max_generations = 10", "max_generations = 10000000"),
            toml,
        ),
        &["ga.max_generations", "at most 100000"],
    );
    let spatial_pose = "task = \"spatial-pose\"\njoints = 7\nseed = 1\n\
                        [estimator]\ngrid = 0.0001\n";
    invalid(
        submit(&farm, spatial_pose, toml),
        &["estimator.grid", "task points", "at most 1000000"],
    );
    invalid(
        submit(
            &farm,
            &spatial_pose.replace("grid = 0.0001", "grid = 0.04\norientations = 50000"),
            toml,
        ),
        &["estimator.orientations", "at most 20000"],
    );
    // An unknown enum value is not silently taken for "detect".
    invalid(submit(&farm, &spec, 99), &["format", "99"]);
    // One evaluation on its own has a larger bound, still finite.
    let arm = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/arm7.toml"),
    )
    .unwrap();
    let fine = format!(
        "{}\n[estimator]\ngrid = 0.001\norientations = 200\n",
        arm.split("[estimator]").next().unwrap()
    );
    invalid(
        evaluate(&farm, &fine),
        &["estimator.grid", "at most 4000000"],
    );
    // The coordinator is still there, with no job stored.
    let jobs = rt().block_on({
        let config = farm.client();
        async move {
            config
                .jobs()
                .await
                .unwrap()
                .list_jobs(proto::ListJobsRequest {})
                .await
        }
    });
    assert!(jobs.unwrap().into_inner().jobs.is_empty());
}

/// A 100,000-character id was echoed into the status message, which then
/// exceeded the header limit: RESOURCE_EXHAUSTED instead of NOT_FOUND.
#[test]
fn a_huge_job_id_is_not_found_with_the_echo_cut() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let id = "x".repeat(100_000);
    let config = farm.client();
    let e = rt()
        .block_on(async move {
            config
                .jobs()
                .await
                .unwrap()
                .get_job(proto::GetJobRequest { id })
                .await
        })
        .unwrap_err();
    assert_eq!(e.code(), tonic::Code::NotFound, "{e:?}");
    assert!(
        e.message().len() < 200,
        "{} bytes echoed",
        e.message().len()
    );
    assert!(e.message().contains("100000 characters"), "{}", e.message());
}

/// The stock Python `grpcio-reflection` client speaks v1alpha only.
#[test]
fn reflection_v1alpha_lists_the_services() {
    use tonic_reflection::pb::v1alpha::{
        server_reflection_client::ServerReflectionClient,
        server_reflection_request::MessageRequest, server_reflection_response::MessageResponse,
        ServerReflectionRequest,
    };
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let config = farm.client();
    let names = rt().block_on(async move {
        let channel = config.channel().await.unwrap();
        let mut client = ServerReflectionClient::new(channel);
        let request = ServerReflectionRequest {
            host: String::new(),
            message_request: Some(MessageRequest::ListServices(String::new())),
        };
        let mut replies = client
            .server_reflection_info(tokio_stream::iter([request]))
            .await
            .unwrap()
            .into_inner();
        let mut names = Vec::new();
        while let Some(r) = replies.message().await.unwrap() {
            if let Some(MessageResponse::ListServicesResponse(l)) = r.message_response {
                names.extend(l.service.into_iter().map(|s| s.name));
            }
        }
        names
    });
    for s in ["ftw.v1.JobService", "ftw.v1.WorkerService"] {
        assert!(
            names.iter().any(|n| n == s),
            "v1alpha lists no {s}: {names:?}"
        );
    }
}
