//! The help that teaches: what the numbers of `ftw evaluate` and `ftw
//! design` are, their units, what each command writes, and the environment
//! of the farm commands. Shown after the options (`after_help`), so that
//! `ftw evaluate --help` answers "what is S_F?" without the docs.

/// After the options of `ftw evaluate`.
pub(crate) const EVALUATE: &str = "\
What it prints:
  W_F     the failure-tolerant workspace: the task points (positions, or poses)
          the arm reaches with every joint inside its limits, and still reaches
          when any failure-prone joint locks anywhere in its range and the
          others move freely.
  S_F     the size of W_F. S_0max: the size of all the arm reaches with no
          limits and no failure. ratio = S_F / S_0max, in percent.
  units   m^2 (planar-position), m^2 rad (planar-pose), m^3 (spatial-position),
          m^3 rad^3 (spatial-pose). Robot files: lengths in metres, angles in
          degrees.
  DOR     degree of redundancy: joints minus the task's dimension (2, 3, 3, 6);
          at least 1.
  grid    cell side as a fraction of the reach R = sum of sqrt(l^2 + d^2):
          planar tasks ceil(1/grid) cells, spatial 2 ceil(1/grid)^2, each times
          the orientation samples of pose tasks (the task points).
Cost: each task point holds about 160 bytes while it runs. An evaluation of
more than 4000000 task points is refused before it starts, with its estimated
memory and time; --max-points N sets the bound. One over a few seconds shows
its progress on stderr.
Files: writes none, except the SVG of --plot FILE.svg.
URDF: `ftw evaluate ARM.urdf --task KIND` reads a serial chain of revolute
  and continuous joints (fixed joints between them composed; anything else
  is refused, naming the joint): the axes become a standard DH table, limits
  come from <limit lower upper> (radians), every joint may fail, and the
  estimator takes its defaults (override with --grid and --orientations).
  Pose tasks need the tool frame after the last joint to be a DH frame.";

/// After the options of `ftw urdf`.
pub(crate) const URDF: &str = "\
Writes the standard DH chain: joint i turns about its z axis, row i's
Tz(d) Tx(l) Rx(alpha) is the next joint's origin, the last leads to a fixed
`tool` link; the first joint's origin is the base (a modified table's first
row). Joint angles are the file's: a joint's `offset` is the yaw of its
origin, after a fixed `jointK_mount` joint that holds the previous row.
Unrestricted joints are `continuous`, the others `revolute` with the file's
limits in radians; read back, the rows and limits are the file's to the bit. URDF holds no
failure-prone joints and no estimator settings: read back with
`ftw evaluate OUT.urdf --task KIND`, every joint may fail. Links carry no
geometry or inertia.";

/// After the options of `ftw design`.
pub(crate) const DESIGN: &str = "\
What it optimises: the ratio S_F / S_0max of `ftw evaluate` (S_F: the size of
the failure-tolerant workspace W_F, the points the arm reaches before and after
any failure-prone joint locks; S_0max: the size of all it reaches; in m^2,
m^2 rad, m^3 or m^3 rad^3 by task), over the job file's free genes (DH
parameters and joint limits given as ranges or omitted), by a genetic algorithm
driven by the job's seed: the same job gives the same result.json byte for byte.
Files written in DIR:
  job.toml         a copy of the job (job.json for a JSON job), which --resume runs
  state.json       the last finished generation, which --resume continues
  result.json      the best design (robot-file fields), its s_f, s_0max and ratio
                   at the verification fidelity, and the best and mean fitness
                   of every generation (history)
  best.toml        the best design as a robot file, for `ftw evaluate`
  best.urdf        the same arm as URDF (revolute joints with its limits)
  convergence.svg  best and mean fitness per generation
  workspace.svg    W_F next to all the arm reaches, at the verification fidelity
  run.json         timings and threads: everything that varies between runs
With --seeds: DIR/seed-S/ holds those files of each seed's run, DIR/jobs/ the job
with each seed set, and DIR/seeds.json every seed's verified ratio with the best,
the median and the worst.
A DIR that holds another job's files is refused unless --force.";

/// After the options of `ftw coordinator`.
pub(crate) const COORDINATOR: &str = "\
Environment:
  FTW_TOKEN         the client token: `ftw submit | watch | result | cancel | jobs`
                    and the dashboard must present it (unset: no token)
  FTW_WORKER_TOKEN  the worker token, required (and different) when FTW_TOKEN is
                    set: `ftw worker` must present it
  FTW_WORKER_CREDENTIALS
                    a file of `identity token` lines, one credential per worker
                    (each token at least 16 characters): a worker presenting its
                    own token as FTW_WORKER_TOKEN has that identity, and a liar
                    caught is refused by identity, not by address
  FTW_TLS_CERT      TLS certificate (PEM) for gRPC; with FTW_TLS_KEY, the key
  RUST_LOG          log filter (default: warn, and the line saying where it listens)";

/// After the options of `ftw worker`.
pub(crate) const WORKER: &str = "\
Environment:
  FTW_COORDINATOR   the coordinator when --coordinator is not given
  FTW_WORKER_TOKEN  the worker token the coordinator requires (not FTW_TOKEN, which
                    is the clients'), or this worker's own credential; a missing
                    or wrong one ends the worker with exit status 2 and
                    UNAUTHENTICATED, a quarantined identity with PERMISSION_DENIED
  FTW_TLS_CA        CA certificate (PEM) to trust for an https coordinator
  RUST_LOG          log filter (default: warn, and the line saying it connected)";

/// After the options of the farm's clients (`ftw submit` and the others).
pub(crate) const CLIENT: &str = "\
Environment:
  FTW_COORDINATOR   the coordinator when --coordinator is not given
  FTW_TOKEN         the client token the coordinator requires, if any
  FTW_TLS_CA        CA certificate (PEM) to trust for an https coordinator";
