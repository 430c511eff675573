# The `ftw` image: one binary, its shared libraries and the dynamic loader on an
# empty base. Coordinator and worker are the same image with different commands.
#
# No base image is pulled (FROM scratch): deploy/build-images.sh builds the release
# binary on this machine, stages it with the libraries `ldd` lists into
# target/deploy/rootfs.tar, and builds this file with the repository as context
# (.dockerignore lets only that tar through). Build with the script, not by hand.
FROM scratch

# Root-owned binary, libraries, /etc/passwd and /etc/group (user ftw = 10001);
# /data owned by 10001 so a fresh named volume mounted there is writable by it.
ADD target/deploy/rootfs.tar /

ENV PATH=/usr/local/bin \
    RUST_LOG=info
USER 10001:10001
# No VOLUME here: a worker needs none, and an image VOLUME would leave an
# anonymous volume behind every `docker run`; compose and the manifests mount one.
WORKDIR /data
# gRPC and Prometheus metrics of `ftw coordinator` (see docker-compose.yml).
EXPOSE 50051 9090
ENTRYPOINT ["ftw"]
CMD ["--help"]
