# the remote link between the operator station and the cell gateway: the SRTP key file, the
# RTP payload of the pose stream, the WAN emulation profiles
area_sources = files(
  'key_file.cpp',
  'link_profile.cpp',
  'pose_rtp.cpp',
)
area_external = []
