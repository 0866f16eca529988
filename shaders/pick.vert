// Projects a skinned vertex for picking (structure index out).
uniform mat4 u_X_KD;
uniform mat4 u_projection;
layout(location = 0) in vec3 a_p_D;
layout(location = 4) in uint a_structure;
flat out int v_structure;
void main() {
  v_structure = int(a_structure);
  gl_Position = u_projection * (u_X_KD * vec4(a_p_D, 1.0));
}
