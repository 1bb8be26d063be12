# One static library per module; includes point one way:
#   core <- image, scene, sh, rt (plain C, no Vulkan); image + sh <- basis (spherical bases, plain C)
#   core <- gpu (Vulkan, knows nothing of scenes or files)
#   passes <- gpu + shaders + scene/image/sh/rt/basis data
#   app (CLI, render, bake, view: the only GLFW user) <- everything
# Each module's sources are the files in its folder.
function(bounce_module name)
  cmake_parse_arguments(M "" "" "DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.c ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  if(srcs)
    add_library(bn_${name} STATIC ${srcs})
    target_include_directories(bn_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(bn_${name} PUBLIC ${M_DEPS})
  else() # a module whose sources have not landed yet
    add_library(bn_${name} INTERFACE)
    target_include_directories(bn_${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(bn_${name} INTERFACE ${M_DEPS})
  endif()
endfunction()

bounce_module(core DEPS Threads::Threads ZLIB::ZLIB m)
# OpenEXR::OpenEXR only for its C interface (ImfCRgbaFile.h): OpenEXRCore 3.1 cannot decode DWAA/DWAB.
bounce_module(image DEPS bn_core OpenEXR::OpenEXRCore OpenEXR::OpenEXR PkgConfig::STB)
bounce_module(scene DEPS bn_core bn_image TinyGLTF::TinyGLTF PkgConfig::STB)
bounce_module(sh DEPS bn_core bn_image)
bounce_module(basis DEPS bn_core bn_image bn_sh)
bounce_module(rt DEPS bn_core bn_scene)
target_include_directories(bn_rt PUBLIC ${CMAKE_SOURCE_DIR}/shaders) # rt structs live in shaders/shared.h
bounce_module(prt DEPS bn_core bn_scene bn_sh bn_rt bn_basis)
bounce_module(gpu DEPS bn_core Vulkan::Vulkan)
bounce_module(passes DEPS bn_gpu bn_shaders bn_scene bn_image bn_sh bn_rt bn_prt bn_basis)
target_include_directories(bn_passes INTERFACE ${CMAKE_SOURCE_DIR}/shaders)

# Everything but the window: what tests and benchmarks link.
add_library(bounce_lib INTERFACE)
target_link_libraries(bounce_lib INTERFACE bn_passes bn_prt bn_gpu bn_scene bn_basis bn_image bn_sh bn_rt bn_core)

file(GLOB APP_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/app/*.c)
if(NOT BOUNCE_VIEWER)
  list(FILTER APP_SRCS EXCLUDE REGEX "/view[^/]*\\.c$") # view.c and every view mode: the only GLFW users
endif()
add_library(bn_app STATIC ${APP_SRCS})
target_link_libraries(bn_app PUBLIC bounce_lib)
target_compile_definitions(bn_app PRIVATE BOUNCE_VERSION="${PROJECT_VERSION}" BOUNCE_GIT_DIR="${CMAKE_SOURCE_DIR}")
if(BOUNCE_VIEWER)
  target_link_libraries(bn_app PUBLIC glfw)
  target_compile_definitions(bn_app PUBLIC BOUNCE_HAVE_VIEWER=1)
endif()
add_executable(bounce ${CMAKE_CURRENT_SOURCE_DIR}/main.c)
target_link_libraries(bounce PRIVATE bn_app)
set_target_properties(bounce PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
install(TARGETS bounce RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
