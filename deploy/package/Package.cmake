# The Debian package: `cd build && cpack --config CPackConfig.cmake` writes
# tessera_VERSION_ARCH.deb with what `cmake --install` installs, under /usr (the
# services' configuration under /etc), and the maintainer scripts of this folder.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME tessera)
set(CPACK_PACKAGE_VENDOR "Tessera developers")
set(CPACK_PACKAGE_CONTACT "Tessera developers <tessera@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "occupancy grids from many range sensors over DDS")
set(CPACK_PACKAGE_DESCRIPTION "Per-sensor processes (lasers, depth cameras, ROS 2 robots) publish inverse
sensor models on Fast DDS; fusion warps and sums them into a log-odds grid; the
gateway keeps a multi-scale wavelet world map and serves tiles, exports, a viewer
and live updates. One command, tessera, with a systemd service per role.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_PREFIX /usr)
# The install scripts see the real prefix (/usr) and put /etc files under DESTDIR.
set(CPACK_SET_DESTDIR ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
# Dependencies computed from the binary's shared libraries (dpkg-shlibdeps), plus
# what the maintainer scripts run (useradd, from passwd).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "passwd")
# EGL's vendor library: libEGL.so.1 is only the dispatcher (libglvnd), and without
# a vendor (Mesa's, or the GPU driver's) --backend gl finds no display.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "libegl-mesa0, libgl1-mesa-dri")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(tessera_conffiles ${PROJECT_BINARY_DIR}/deploy/package/conffiles)
file(WRITE ${tessera_conffiles} "/etc/tessera/fusion.env\n/etc/tessera/gateway.env\n")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
  ${CMAKE_CURRENT_LIST_DIR}/postinst ${CMAKE_CURRENT_LIST_DIR}/prerm ${CMAKE_CURRENT_LIST_DIR}/postrm
  ${tessera_conffiles})
# The version is read when the package is made, from the header the binary was
# built with (PackageVersion.cmake), so that it names the same commit.
set(TESSERA_VERSION_HEADER_FOR_CPACK ${PROJECT_BINARY_DIR}/app/generated/TesseraVersion.h)
configure_file(${CMAKE_CURRENT_LIST_DIR}/PackageVersion.cmake.in ${PROJECT_BINARY_DIR}/deploy/package/PackageVersion.cmake @ONLY)
set(CPACK_PROJECT_CONFIG_FILE ${PROJECT_BINARY_DIR}/deploy/package/PackageVersion.cmake)
include(CPack)
