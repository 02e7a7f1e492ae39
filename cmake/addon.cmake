# Assembles the installable add-on folder ${MIMIC_ADDON_DIR}:
#   addon/*.py          -> mimic/            (bl_info, registration, bpy operators, panels)
#   addon/presets/      -> mimic/presets/    (the Fit panel's shipped presets)
#   README.md           -> mimic/README.md   (the guide the panels' help buttons show)
#   operators/          -> mimic/operators/  (the bpy-free pipeline, command line, batch runner)
#   data/templates/     -> mimic/templates/  (the shipped generic head)
#   blend_files/*.blend -> mimic/blend_files/
#   _core module        -> mimic/            (built by native/python)
#   third_party/wheels/ -> mimic/wheels/     (pure-Python dependencies, see third_party/README.md)
#   blender_manifest.toml for Blender 4.2+ extensions, beside bl_info.
# It also links build/blender_scripts/addons/mimic to it, so that BLENDER_USER_SCRIPTS pointing
# there makes Blender find the add-on without installing it (the test tiers do this).
# It runs on every build so that an edited Python file is always what the tests see.

set(MIMIC_MANIFEST_IN ${CMAKE_SOURCE_DIR}/cmake/blender_manifest.toml.in)
add_custom_target(mimic_addon ALL
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
    -DADDON_DIR=${MIMIC_ADDON_DIR}
    -DVERSION=${PROJECT_VERSION}
    -DMANIFEST_IN=${MIMIC_MANIFEST_IN}
    -DSCRIPTS_DIR=${CMAKE_BINARY_DIR}/blender_scripts
    -P ${CMAKE_SOURCE_DIR}/cmake/assemble_addon.cmake
  COMMENT "Assembling the Mimic add-on in ${MIMIC_ADDON_DIR}"
  VERBATIM)
add_dependencies(mimic_addon _core)

# `cmake --build build --target mimic_zip` writes build/mimic-<version>.zip for Blender's installer.
add_custom_target(mimic_zip
  COMMAND ${CMAKE_COMMAND} -E tar cf ${CMAKE_BINARY_DIR}/mimic-${PROJECT_VERSION}.zip --format=zip
          -- mimic
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
  DEPENDS mimic_addon
  VERBATIM)
