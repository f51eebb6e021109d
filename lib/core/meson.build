# wire formats of the custom caps, KUKA A/B/C rotations, the error taxonomy, UDP receive, the
# pose and observation CSV formats, a windowed lower envelope
area_sources = files(
  'cpu_affinity.cpp',
  'kuka_rotation.cpp',
  'latency_log.cpp',
  'csv.cpp',
  'observation_csv.cpp',
  'percentile.cpp',
  'pose_csv.cpp',
  'second_min.cpp',
  'data_path.cpp',
  'udp_recv.cpp',
  'wire.cpp',
)
area_external = [eigen_dep, threads_dep, m_dep]
