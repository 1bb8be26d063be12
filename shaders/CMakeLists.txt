# Shaders are build products: every shaders/*.{vert,frag,comp} is compiled by glslangValidator with a
# depfile (so editing an included file rebuilds exactly its users) and embedded into bn_shaders.
# The list of shaders is the folder itself; spirv_embed turns it into the enum shader_id.
file(GLOB BOUNCE_SHADER_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*.vert ${CMAKE_CURRENT_SOURCE_DIR}/*.frag ${CMAKE_CURRENT_SOURCE_DIR}/*.comp)
list(SORT BOUNCE_SHADER_SOURCES)

set(SPV_DIR ${CMAKE_CURRENT_BINARY_DIR}/spv)
file(MAKE_DIRECTORY ${SPV_DIR})
set(BOUNCE_SPV)
foreach(src ${BOUNCE_SHADER_SOURCES})
  get_filename_component(name ${src} NAME)
  set(spv ${SPV_DIR}/${name}.spv)
  add_custom_command(OUTPUT ${spv}
    COMMAND Vulkan::glslangValidator --target-env vulkan1.3 --quiet -g
            -I${CMAKE_CURRENT_SOURCE_DIR} --depfile ${spv}.d -o ${spv} ${src}
    MAIN_DEPENDENCY ${src}
    DEPFILE ${spv}.d
    COMMENT "glslang ${name}"
    VERBATIM)
  list(APPEND BOUNCE_SPV ${spv})
endforeach()

add_executable(spirv_embed ${CMAKE_SOURCE_DIR}/src/tools/spirv_embed.c)
set(GEN ${CMAKE_CURRENT_BINARY_DIR}/gen)
add_custom_command(OUTPUT ${GEN}/shaders_gen.c ${GEN}/shaders_gen.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${GEN}
  COMMAND spirv_embed ${GEN}/shaders_gen.c ${GEN}/shaders_gen.h ${BOUNCE_SPV}
  DEPENDS spirv_embed ${BOUNCE_SPV}
  COMMENT "embedding SPIR-V"
  VERBATIM)
add_library(bn_shaders STATIC ${GEN}/shaders_gen.c)
target_include_directories(bn_shaders PUBLIC ${GEN} ${CMAKE_CURRENT_SOURCE_DIR})
