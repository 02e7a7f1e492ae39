# mimic_imported_library(TARGET LIBRARY INCLUDE_DIR): the imported target a find module defines
# for the library it located (its file and its headers), unless it is defined already.
function(mimic_imported_library target library include_dir)
  if(NOT TARGET ${target})
    add_library(${target} UNKNOWN IMPORTED)
    set_target_properties(${target} PROPERTIES
      IMPORTED_LOCATION ${library}
      INTERFACE_INCLUDE_DIRECTORIES ${include_dir})
  endif()
endfunction()
