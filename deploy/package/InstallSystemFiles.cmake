# Installs what lives outside the prefix's usual folders, with paths decided at
# install time (not at configure time) so that one build serves `cmake --install
# --prefix P` and CPack (prefix /usr): the systemd units, which name the installed
# binary and the configuration folder, their shared drop-in, the sysusers file, and
# the environment files.
# The configuration folder is /etc for the prefix /usr and P/etc otherwise (the
# GNUInstallDirs rule). Run by install(SCRIPT) with TESSERA_SOURCE_DIR and TESSERA_BINARY_DIR set.
set(prefix "${CMAKE_INSTALL_PREFIX}")
if(prefix STREQUAL "/usr")
  set(config_dir "/etc/tessera")
else()
  set(config_dir "${prefix}/etc/tessera")
endif()
set(TESSERA_BINARY "${prefix}/bin/tessera")
set(TESSERA_CONFIG_DIR "${config_dir}")
set(TESSERA_DOC_DIR "${prefix}/share/doc/tessera")

set(units_out "${TESSERA_BINARY_DIR}/deploy/systemd-units")
file(MAKE_DIRECTORY "${units_out}")
file(GLOB unit_templates "${TESSERA_SOURCE_DIR}/deploy/systemd/*.service.in")
set(units "")
foreach(t IN LISTS unit_templates)
  get_filename_component(name "${t}" NAME)
  string(REGEX REPLACE "\\.in$" "" name "${name}")
  configure_file("${t}" "${units_out}/${name}" @ONLY)
  list(APPEND units "${units_out}/${name}")
endforeach()
file(INSTALL ${units} DESTINATION "${prefix}/lib/systemd/system")
file(INSTALL "${TESSERA_SOURCE_DIR}/deploy/systemd/tessera-.service.d/tessera.conf"
  DESTINATION "${prefix}/lib/systemd/system/tessera-.service.d")
file(INSTALL "${TESSERA_SOURCE_DIR}/deploy/systemd/tessera.sysusers" DESTINATION "${prefix}/lib/sysusers.d"
  RENAME tessera.conf)
file(INSTALL "${TESSERA_SOURCE_DIR}/deploy/systemd/fusion.env" "${TESSERA_SOURCE_DIR}/deploy/systemd/gateway.env"
  DESTINATION "${config_dir}")
# Per-sensor files go here (laser/ID.env, depth/ID.env), from the examples in share/tessera/systemd.
file(MAKE_DIRECTORY "$ENV{DESTDIR}${config_dir}/laser" "$ENV{DESTDIR}${config_dir}/depth")
