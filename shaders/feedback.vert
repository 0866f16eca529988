// Skins every vertex once per frame into a buffer (transform feedback, rasteriser off); the
// draw passes then read the skinned vertices, so the skinning runs once however many passes
// (five region layers, the combined image, picking) use it. The tests read it back as well.
out vec3 f_p_D;  // skinned position, m, frame D
out vec3 f_n_D;  // skinned unit normal, frame D
void main() {
  skin(f_p_D, f_n_D);
  gl_Position = vec4(0.0, 0.0, 0.0, 1.0);
}
