project('sensorguide', 'cpp',
  version: '0.1.0',
  meson_version: '>= 1.0.0',
  license: 'LGPL-2.1-or-later',
  default_options: [
    'cpp_std=c++17',
    'warning_level=2',
    'buildtype=debugoptimized',
  ])

cxx = meson.get_compiler('cpp')

gst_req = '>= 1.22.0'
glib_dep = dependency('glib-2.0', version: '>= 2.74')
gobject_dep = dependency('gobject-2.0')
gio_dep = dependency('gio-2.0')
gst_dep = dependency('gstreamer-1.0', version: gst_req)
gstbase_dep = dependency('gstreamer-base-1.0', version: gst_req)
gstvideo_dep = dependency('gstreamer-video-1.0', version: gst_req)
gstapp_dep = dependency('gstreamer-app-1.0', version: gst_req)
gstrtp_dep = dependency('gstreamer-rtp-1.0', version: gst_req)
gstnet_dep = dependency('gstreamer-net-1.0', version: gst_req)
gstcheck_dep = dependency('gstreamer-check-1.0', version: gst_req)
# OpenCV 4.6 and Eigen headers are not warning-clean: treat them as system headers.
opencv_dep = dependency('opencv4', version: '>= 4.6', include_type: 'system')
eigen_dep = dependency('eigen3', version: '>= 3.4', include_type: 'system')
pugixml_dep = dependency('pugixml')
aravis_dep = dependency('aravis-0.8', required: false)
threads_dep = dependency('threads')
m_dep = cxx.find_library('m', required: false)

plugins_install_dir = get_option('libdir') / 'gstreamer-1.0'

cdata = configuration_data()
cdata.set_quoted('PACKAGE', 'sensorguide')
cdata.set_quoted('VERSION', meson.project_version())
cdata.set_quoted('GST_LICENSE', 'LGPL')
cdata.set_quoted('GST_PACKAGE_NAME', 'sensorguide')
cdata.set_quoted('GST_PACKAGE_ORIGIN', 'https://example.invalid/sensorguide')
cdata.set_quoted('SG_SOURCE_ROOT', meson.project_source_root())
sg_data_dir = get_option('prefix') / get_option('datadir') / 'sensorguide'
cdata.set_quoted('SG_DATA_DIR', sg_data_dir)
configure_file(output: 'config.h', configuration: cdata)
config_inc = include_directories('.')

plugin_cpp_args = ['-DHAVE_CONFIG_H']

# Shipped files the elements default to (see lib/core/data_path.h).
install_subdir('rsi', install_dir: sg_data_dir)
install_subdir('data/virtual-cell', install_dir: sg_data_dir / 'data')

subdir('lib')
subdir('plugins')
subdir('tools')
subdir('tests')
subdir('bench')
