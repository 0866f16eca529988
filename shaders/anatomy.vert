// Skins a vertex and projects it with the camera model's exact projection.
uniform mat4 u_X_KD;        // camera frame K from D (R_KD, t_KD)
uniform mat4 u_projection;  // K -> clip, built from fx, fy, cx, cy, width, height, near, far
uniform samplerBuffer u_structure_colour;  // per structure straight RGBA

out vec3 v_p_K;
out vec3 v_n_K;
flat out vec4 v_colour;

void main() {
  vec3 p_D;
  vec3 n_D;
  skin(p_D, n_D);
  vec4 p_K = u_X_KD * vec4(p_D, 1.0);
  v_p_K = p_K.xyz;
  v_n_K = mat3(u_X_KD) * n_D;
  v_colour = texelFetch(u_structure_colour, int(a_structure));
  gl_Position = u_projection * p_K;
}
