uniform mat4 u_X_KD;
uniform mat4 u_projection;
flat out int v_structure;
void main() {
  vec3 p_D;
  vec3 n_D;
  skin(p_D, n_D);
  v_structure = int(a_structure);
  gl_Position = u_projection * (u_X_KD * vec4(p_D, 1.0));
}
