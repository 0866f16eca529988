// Projects a skinned vertex (from feedback.vert) with the camera model's exact projection.
uniform mat4 u_X_KD;        // camera frame K from D (R_KD, t_KD)
uniform mat4 u_projection;  // K -> clip, built from fx, fy, cx, cy, width, height, near, far
uniform samplerBuffer u_structure_colour;  // per structure straight RGBA

layout(location = 0) in vec3 a_p_D;        // skinned position, m, frame D
layout(location = 1) in vec3 a_n_D;        // skinned unit normal, frame D
layout(location = 4) in uint a_structure;  // structure index in the model

out vec3 v_p_K;
out vec3 v_n_K;
flat out vec4 v_colour;

void main() {
  vec4 p_K = u_X_KD * vec4(a_p_D, 1.0);
  v_p_K = p_K.xyz;
  v_n_K = mat3(u_X_KD) * a_n_D;
  v_colour = texelFetch(u_structure_colour, int(a_structure));
  gl_Position = u_projection * p_K;
}
