//! The generated protobuf and gRPC code of package `ftw.v1`
//! (`proto/ftw/v1/farm.proto`, compiled by `build.rs`), and its file
//! descriptor set for gRPC reflection. The farm's modules speak the wire
//! through it; the clients outside the crate use the typed client instead.
#![allow(missing_docs, clippy::all)]

tonic::include_proto!("ftw.v1");

/// The encoded file descriptor set of `ftw.v1`, served by gRPC reflection.
pub const FILE_DESCRIPTOR_SET: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/ftw_v1_descriptor.bin"));
