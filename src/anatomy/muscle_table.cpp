// The attachment table: origin, insertion and architecture of each muscle generate_muscles.cpp
// builds from its attachments, and the FMA ids of all the generated muscles.
//
// Sources:
//  - attachments (which bone, which part of it), architecture and the tendons: Standring (ed.),
//    Gray's Anatomy, 41st ed., Elsevier 2016, the chapters of each region (the origin_text /
//    insertion_text columns say it in short). Each landmark encodes that description as
//    fractions of the bone's bounding box (muscle_attach.hpp); the numbers are this project's.
//    Where the generated skeleton lacks the bone (phalanges, navicular), the insertion is the
//    nearest generated bone on the tendon's course (the metacarpal or metatarsal head, the
//    medial cuneiform), as the column says.
//  - belly half thickness and breadth: this project's estimates for a reference man of 1.75 m
//    from Gray's descriptions of each muscle's size and shape (not measured cross-sections; the
//    physiological cross-sections of open models such as Rajagopal et al. 2016, IEEE TBME
//    63(10), would be the next source to check them against).
//  - FMA ids: the BodyParts3D 4.0 IS-A element table (../shared/data/bodyparts3d/
//    isa_element_parts.txt, DBCLS) for the sided concepts ("right flexor carpi radialis");
//    where it has none, the unsided FMA concept (FMA 3.x, as Uberon cross-references it:
//    deltoid FMA32521, biceps brachii FMA37670, masseter FMA48996, …).
#include <map>

#include "muscle_attach.hpp"

namespace anatomirror::anatomy::detail::muscles {

namespace {

using core::JointId;
using A = Architecture;

}  // namespace

const std::vector<MuscleSpec>& attachment_table() {
  // Landmarks: {bone, lateral, up, front}. Arm in the anatomical position (palm forward:
  // radius and thumb lateral, flexors anterior); foot bones lie along −z (front = distal).
  static const std::vector<MuscleSpec> kTable = {
      // ---- shoulder girdle and arm ----
      {"coracobrachialis", "FMA37665", "FMA37666", A::Fusiform, JointId::ShoulderRight,
       {{"scapula", 0.85, 0.90, 1.0}}, {}, {"humerus", 0.15, 0.50, 0.65}, 0.007, 1.2, 0.08, 0.10,
       "coracoid process (apex, with the short head of biceps)", "medial shaft of the humerus, mid-length"},
      {"supraspinatus", "FMA32544", "FMA32545", A::Pennate, JointId::ShoulderRight,
       {{"scapula", 0.25, 0.90, 0.30}}, {}, {"humerus", 0.85, 1.0, 0.55}, 0.009, 1.5, 0.0, 0.15,
       "supraspinous fossa of the scapula", "superior facet of the greater tubercle"},
      {"subscapularis", "FMA13414", "FMA13415", A::Pennate, JointId::ShoulderRight,
       {{"scapula", 0.30, 0.45, 0.90}}, {}, {"humerus", 0.40, 0.93, 0.95}, 0.009, 2.2, 0.0, 0.12,
       "subscapular fossa", "lesser tubercle of the humerus"},
      {"teres minor", "FMA32553", "FMA32554", A::Fusiform, JointId::ShoulderRight,
       {{"scapula", 0.75, 0.40, 0.25}}, {}, {"humerus", 0.85, 0.92, 0.15}, 0.007, 1.3, 0.0, 0.12,
       "upper lateral border of the scapula (dorsal surface)", "inferior facet of the greater tubercle"},
      {"levator scapulae", "FMA32540", "FMA32541", A::Fusiform, JointId::SpineShoulder,
       {{"atlas", 1.0, 0.5, 0.5}, {"third cervical vertebra", 1.0, 0.5, 0.5}}, {}, {"scapula", 0.05, 1.0, 0.35},
       0.007, 1.3, 0.05, 0.05, "transverse processes of C1–C4", "medial border of the scapula, superior angle to spine"},
      {"rhomboid minor", "FMA13383", "FMA13384", A::Flat, JointId::SpineShoulder,
       {{"seventh cervical vertebra", 0.5, 0.5, 0.0}}, {}, {"scapula", 0.0, 0.80, 0.40}, 0.004, 3.0, 0.0, 0.0,
       "nuchal ligament, spines of C7–T1", "medial border of the scapula at the root of its spine"},
      {"rhomboid major", "FMA13381", "FMA13382", A::Flat, JointId::SpineShoulder,
       {{"second thoracic vertebra", 0.5, 0.5, 0.0}, {"fifth thoracic vertebra", 0.5, 0.5, 0.0}}, {},
       {"scapula", 0.0, 0.35, 0.40}, 0.004, 3.0, 0.0, 0.0, "spines of T2–T5",
       "medial border of the scapula below its spine"},
      {"pectoralis minor", "FMA13375", "FMA13376", A::Flat, JointId::SpineMid,
       {{"third rib", 0.55, 0.30, 1.0}, {"fifth rib", 0.55, 0.30, 1.0}}, {}, {"scapula", 0.85, 0.90, 1.0}, 0.005,
       2.5, 0.0, 0.08, "ribs 3–5 near their costal cartilages", "coracoid process (medial border)"},
      {"subclavius", "FMA13412", "FMA13411", A::Fusiform, JointId::SpineShoulder,
       {{"first rib", 0.35, 0.50, 1.0}}, {}, {"clavicle", 0.55, 0.0, 0.50}, 0.004, 1.3, 0.15, 0.0,
       "first rib and its costal cartilage", "groove on the inferior middle third of the clavicle"},
      // ---- forearm: flexor compartment (common flexor origin, medial epicondyle) ----
      {"pronator teres", "FMA38450", "FMA38450", A::Fusiform, JointId::ElbowRight,
       {{"humerus", 0.02, 0.06, 0.60}, {"ulna", 0.60, 0.92, 1.0}}, {}, {"radius", 1.0, 0.55, 0.60}, 0.008, 1.4, 0.0,
       0.15, "medial epicondyle (humeral head), coronoid process (ulnar head)", "lateral radius, mid-shaft"},
      {"flexor carpi radialis", "FMA38460", "FMA38461", A::Fusiform, JointId::ElbowRight,
       {{"humerus", 0.02, 0.04, 0.65}}, {}, {"second metacarpal bone", 0.5, 1.0, 1.0}, 0.007, 1.3, 0.03, 0.45,
       "medial epicondyle", "palmar base of the second metacarpal"},
      {"palmaris longus", "FMA38463", "FMA38464", A::Fusiform, JointId::ElbowRight,
       {{"humerus", 0.03, 0.03, 0.70}}, {}, {"third metacarpal bone", 0.5, 0.70, 1.0}, 0.004, 1.4, 0.03, 0.5,
       "medial epicondyle", "palmar aponeurosis (over the metacarpals)"},
      {"flexor carpi ulnaris", "FMA38465", "FMA38465", A::Pennate, JointId::ElbowRight,
       {{"humerus", 0.0, 0.05, 0.45}, {"ulna", 0.30, 0.85, 0.0}}, {}, {"pisiform", 0.5, 0.5, 1.0}, 0.008, 1.4, 0.0,
       0.18, "medial epicondyle (humeral head), olecranon and posterior ulna (ulnar head)",
       "pisiform (and through it hamate and fifth metacarpal)"},
      {"flexor digitorum superficialis", "FMA38470", "FMA38471", A::Pennate, JointId::ElbowRight,
       {{"humerus", 0.02, 0.04, 0.55}, {"radius", 0.60, 0.70, 1.0}}, {}, {"third metacarpal bone", 0.5, 0.0, 1.0},
       0.009, 1.7, 0.0, 0.35, "medial epicondyle and coronoid (humero-ulnar head), anterior radius (radial head)",
       "middle phalanges of digits 2–5 (here: over the metacarpal heads)"},
      {"flexor digitorum profundus", "FMA38479", "FMA38480", A::Pennate, JointId::ElbowRight,
       {{"ulna", 0.50, 0.75, 1.0}}, {}, {"fourth metacarpal bone", 0.5, 0.0, 1.0}, 0.009, 1.6, 0.0, 0.35,
       "anterior and medial ulna, interosseous membrane", "distal phalanges of digits 2–5 (here: metacarpal heads)"},
      {"flexor pollicis longus", "FMA38482", "FMA38484", A::Pennate, JointId::ElbowRight,
       {{"radius", 0.50, 0.60, 1.0}}, {}, {"first metacarpal bone", 0.5, 0.0, 1.0}, 0.006, 1.5, 0.0, 0.35,
       "anterior radius, interosseous membrane", "distal phalanx of the thumb (here: first metacarpal head)"},
      {"pronator quadratus", "FMA38454", "FMA38455", A::Flat, JointId::ElbowRight,
       {{"ulna", 0.50, 0.08, 1.0}}, {}, {"radius", 0.45, 0.08, 1.0}, 0.003, 3.0, 0.0, 0.0,
       "distal quarter of the anterior ulna", "distal quarter of the anterior radius"},
      // ---- forearm: extensor compartment (common extensor origin, lateral epicondyle) ----
      {"extensor carpi radialis longus", "FMA38495", "FMA38496", A::Fusiform, JointId::ElbowRight,
       {{"humerus", 1.0, 0.13, 0.50}}, {}, {"second metacarpal bone", 0.5, 1.0, 0.0}, 0.008, 1.3, 0.0, 0.45,
       "lateral supracondylar ridge of the humerus", "dorsal base of the second metacarpal"},
      {"extensor carpi radialis brevis", "FMA38498", "FMA38499", A::Fusiform, JointId::ElbowRight,
       {{"humerus", 1.0, 0.04, 0.45}}, {}, {"third metacarpal bone", 0.5, 1.0, 0.0}, 0.007, 1.3, 0.0, 0.45,
       "lateral epicondyle", "dorsal base of the third metacarpal"},
      {"extensor digitorum", "FMA38501", "FMA38502", A::Fusiform, JointId::ElbowRight,
       {{"humerus", 1.0, 0.03, 0.35}}, {}, {"third metacarpal bone", 0.5, 0.0, 0.0}, 0.008, 1.4, 0.0, 0.35,
       "lateral epicondyle", "extensor expansions of digits 2–5 (here: dorsal metacarpal heads)"},
      {"extensor digiti minimi", "FMA38504", "FMA38505", A::Fusiform, JointId::ElbowRight,
       {{"humerus", 0.98, 0.03, 0.30}}, {}, {"fifth metacarpal bone", 0.5, 0.0, 0.0}, 0.004, 1.3, 0.0, 0.40,
       "lateral epicondyle", "extensor expansion of the little finger (here: fifth metacarpal head)"},
      {"extensor carpi ulnaris", "FMA38507", "FMA38508", A::Fusiform, JointId::ElbowRight,
       {{"humerus", 0.97, 0.03, 0.25}, {"ulna", 0.50, 0.70, 0.0}}, {}, {"fifth metacarpal bone", 0.2, 1.0, 0.3},
       0.007, 1.3, 0.0, 0.30, "lateral epicondyle and posterior border of the ulna", "base of the fifth metacarpal"},
      {"anconeus", "FMA37705", "FMA37706", A::Flat, JointId::ElbowRight,
       {{"humerus", 0.95, 0.03, 0.20}}, {}, {"ulna", 0.70, 0.88, 0.0}, 0.005, 1.8, 0.0, 0.0,
       "posterior lateral epicondyle", "lateral olecranon and upper posterior ulna"},
      {"supinator", "FMA38513", "FMA38514", A::Flat, JointId::ElbowRight,
       {{"humerus", 1.0, 0.02, 0.40}, {"ulna", 0.80, 0.85, 0.30}}, {}, {"radius", 1.0, 0.78, 0.60}, 0.004, 2.5, 0.0,
       0.0, "lateral epicondyle, supinator crest of the ulna", "lateral proximal third of the radius"},
      {"abductor pollicis longus", "FMA38516", "FMA38517", A::Fusiform, JointId::ElbowRight,
       {{"ulna", 0.80, 0.60, 0.0}, {"radius", 0.60, 0.55, 0.0}}, {}, {"first metacarpal bone", 0.8, 1.0, 0.5}, 0.005,
       1.4, 0.0, 0.35, "posterior ulna, radius and interosseous membrane", "base of the first metacarpal"},
      {"extensor pollicis brevis", "FMA38519", "FMA38520", A::Fusiform, JointId::ElbowRight,
       {{"radius", 0.50, 0.40, 0.0}}, {}, {"first metacarpal bone", 0.6, 0.0, 0.0}, 0.004, 1.3, 0.0, 0.40,
       "posterior radius, interosseous membrane", "proximal phalanx of the thumb (here: first metacarpal head)"},
      {"extensor pollicis longus", "FMA38522", "FMA38523", A::Fusiform, JointId::ElbowRight,
       {{"ulna", 0.60, 0.50, 0.0}}, {}, {"first metacarpal bone", 0.3, 0.0, 0.0}, 0.004, 1.3, 0.0, 0.45,
       "posterior ulna, middle third", "distal phalanx of the thumb (here: first metacarpal head)"},
      {"extensor indicis", "FMA38525", "FMA38526", A::Fusiform, JointId::ElbowRight,
       {{"ulna", 0.60, 0.30, 0.0}}, {}, {"second metacarpal bone", 0.5, 0.0, 0.0}, 0.004, 1.3, 0.0, 0.40,
       "posterior ulna, distal third", "extensor expansion of the index (here: second metacarpal head)"},
      // ---- hand ----
      {"abductor pollicis brevis", "FMA37386", "FMA37387", A::Fusiform, JointId::WristRight,
       {{"trapezium", 0.5, 0.5, 1.0}}, {}, {"first metacarpal bone", 1.0, 0.0, 0.8}, 0.004, 1.5, 0.0, 0.1,
       "scaphoid and trapezium tubercles, flexor retinaculum",
       "lateral base of the thumb's proximal phalanx (here: first metacarpal head)"},
      {"flexor pollicis brevis", "FMA37388", "FMA37389", A::Fusiform, JointId::WristRight,
       {{"trapezium", 0.3, 0.3, 1.0}}, {}, {"first metacarpal bone", 0.6, 0.0, 1.0}, 0.004, 1.4, 0.0, 0.1,
       "trapezium tubercle, flexor retinaculum", "base of the thumb's proximal phalanx (here: first metacarpal head)"},
      {"opponens pollicis", "FMA37390", "FMA37391", A::Flat, JointId::WristRight,
       {{"trapezium", 0.6, 0.6, 1.0}}, {}, {"first metacarpal bone", 1.0, 0.5, 0.6}, 0.003, 2.0, 0.0, 0.0,
       "trapezium tubercle, flexor retinaculum", "lateral border of the first metacarpal"},
      {"abductor digiti minimi of hand", "FMA37382", "FMA37382", A::Fusiform, JointId::WristRight,
       {{"pisiform", 0.5, 0.5, 0.5}}, {}, {"fifth metacarpal bone", 0.0, 0.0, 0.5}, 0.004, 1.4, 0.0, 0.1,
       "pisiform", "medial base of the little finger's proximal phalanx (here: fifth metacarpal head)"},
      {"flexor digiti minimi brevis of hand", "FMA37383", "FMA37383", A::Fusiform, JointId::WristRight,
       {{"hamate", 0.3, 0.5, 1.0}}, {}, {"fifth metacarpal bone", 0.2, 0.0, 1.0}, 0.003, 1.4, 0.0, 0.1,
       "hook of the hamate", "base of the little finger's proximal phalanx (here: fifth metacarpal head)"},
      // ---- hip ----
      {"iliacus", "FMA22322", "FMA22323", A::Flat, JointId::HipRight,
       {{"hip bone", 0.75, 0.85, 0.75}}, {{"hip bone", 0.55, 0.40, 1.0}}, {"femur", 0.20, 0.86, 0.40}, 0.008, 2.2,
       0.0, 0.10, "iliac fossa", "lesser trochanter (with psoas major)"},
      {"pectineus", "FMA22450", "FMA22451", A::Flat, JointId::HipRight,
       {{"hip bone", 0.25, 0.30, 1.0}}, {}, {"femur", 0.30, 0.86, 0.20}, 0.007, 1.8, 0.0, 0.05,
       "pecten pubis", "pectineal line of the femur"},
      {"adductor brevis", "FMA22452", "FMA22454", A::Flat, JointId::HipRight,
       {{"hip bone", 0.10, 0.15, 0.90}}, {}, {"femur", 0.40, 0.78, 0.0}, 0.009, 1.8, 0.0, 0.05,
       "body and inferior ramus of the pubis", "upper linea aspera"},
      {"tensor fasciae latae", "FMA22425", "FMA22426", A::Fusiform, JointId::HipRight,
       {{"hip bone", 0.90, 0.80, 1.0}}, {}, {"femur", 1.0, 0.72, 0.65}, 0.008, 1.4, 0.0, 0.0,
       "anterior superior iliac spine", "iliotibial tract (the belly ends in the upper thigh)"},
      {"gluteus minimus", "FMA22332", "FMA22333", A::Flat, JointId::HipRight,
       {{"hip bone", 0.90, 0.78, 0.50}}, {}, {"femur", 1.0, 0.96, 0.80}, 0.006, 2.5, 0.0, 0.10,
       "outer ilium between the anterior and inferior gluteal lines", "anterior greater trochanter"},
      {"piriformis", "FMA22340", "FMA22341", A::Fusiform, JointId::HipRight,
       {{"sacrum", 0.70, 0.55, 1.0}}, {}, {"femur", 0.90, 1.0, 0.40}, 0.007, 1.5, 0.0, 0.15,
       "anterior sacrum (S2–S4)", "upper border of the greater trochanter"},
      {"obturator internus", "FMA22324", "FMA22325", A::Flat, JointId::HipRight,
       {{"hip bone", 0.30, 0.25, 0.60}}, {{"hip bone", 0.45, 0.22, 0.15}}, {"femur", 0.80, 0.96, 0.30}, 0.005, 2.0,
       0.0, 0.25, "inner obturator membrane and its margin", "medial greater trochanter (over the lesser sciatic notch)"},
      {"quadratus femoris", "FMA22338", "FMA22339", A::Flat, JointId::HipRight,
       {{"hip bone", 0.45, 0.05, 0.25}}, {}, {"femur", 0.80, 0.90, 0.0}, 0.006, 1.8, 0.0, 0.0,
       "lateral ischial tuberosity", "quadrate tubercle on the intertrochanteric crest"},
      // ---- leg and foot ----
      {"extensor digitorum longus", "FMA22548", "FMA22549", A::Pennate, JointId::KneeRight,
       {{"tibia", 1.0, 0.95, 0.60}, {"fibula", 0.50, 0.70, 1.0}}, {{"tibia", 0.75, 0.02, 1.0}},
       {"third metatarsal bone", 0.5, 1.0, 1.0}, 0.007, 1.3, 0.0, 0.40, "lateral tibial condyle, anterior fibula",
       "middle and distal phalanges of toes 2–5 (here: dorsal metatarsal heads)"},
      {"extensor hallucis longus", "FMA22546", "FMA22547", A::Pennate, JointId::KneeRight,
       {{"fibula", 0.30, 0.50, 1.0}}, {{"tibia", 0.55, 0.02, 1.0}}, {"first metatarsal bone", 0.5, 1.0, 1.0}, 0.005,
       1.3, 0.0, 0.45, "middle anterior fibula, interosseous membrane",
       "base of the big toe's distal phalanx (here: first metatarsal head)"},
      {"fibularis brevis", "FMA22554", "FMA22555", A::Pennate, JointId::KneeRight,
       {{"fibula", 1.0, 0.30, 0.50}}, {{"fibula", 0.8, 0.0, 0.2}}, {"fifth metatarsal bone", 1.0, 0.5, 0.0}, 0.007,
       1.3, 0.0, 0.35, "lower two thirds of the lateral fibula", "tuberosity of the fifth metatarsal"},
      {"tibialis posterior", "FMA65018", "FMA65019", A::Pennate, JointId::KneeRight,
       {{"tibia", 0.80, 0.75, 0.10}, {"fibula", 0.10, 0.75, 0.20}}, {{"tibia", 0.0, 0.03, 0.40}},
       {"medial cuneiform bone", 0.0, 0.5, 0.3}, 0.008, 1.4, 0.0, 0.35, "posterior tibia, fibula, interosseous membrane",
       "navicular tuberosity and medial cuneiform (here: medial cuneiform)"},
      {"flexor digitorum longus", "FMA65016", "FMA65017", A::Pennate, JointId::KneeRight,
       {{"tibia", 0.30, 0.60, 0.0}}, {{"tibia", 0.0, 0.0, 0.30}}, {"third metatarsal bone", 0.5, 0.0, 1.0}, 0.006, 1.4,
       0.0, 0.45, "posterior tibia below the soleal line",
       "distal phalanges of toes 2–5 (here: plantar metatarsal heads)"},
      {"flexor hallucis longus", "FMA65014", "FMA65015", A::Pennate, JointId::KneeRight,
       {{"fibula", 0.20, 0.40, 0.0}}, {{"talus", 0.40, 0.30, 0.0}}, {"first metatarsal bone", 0.5, 0.0, 1.0}, 0.007,
       1.4, 0.0, 0.45, "lower two thirds of the posterior fibula",
       "base of the big toe's distal phalanx (here: plantar first metatarsal head)"},
      {"popliteus", "FMA22591", "FMA22592", A::Flat, JointId::KneeRight,
       {{"femur", 1.0, 0.03, 0.30}}, {}, {"tibia", 0.30, 0.82, 0.0}, 0.005, 2.0, 0.10, 0.0,
       "lateral femoral condyle", "posterior tibia above the soleal line"},
      {"plantaris", "FMA22560", "FMA22561", A::Fusiform, JointId::KneeRight,
       {{"femur", 0.80, 0.06, 0.0}}, {}, {"calcaneus", 0.40, 0.55, 0.0}, 0.004, 1.3, 0.0, 0.80,
       "lateral supracondylar line of the femur", "posterior calcaneus (medial to the calcaneal tendon)"},
      {"abductor hallucis", "FMA37459", "FMA37460", A::Fusiform, JointId::AnkleRight,
       {{"calcaneus", 0.0, 0.20, 0.05}}, {}, {"first metatarsal bone", 0.0, 0.30, 1.0}, 0.006, 1.5, 0.0, 0.15,
       "medial process of the calcaneal tuberosity", "medial base of the big toe's proximal phalanx (here: first metatarsal head)"},
      {"flexor digitorum brevis", "FMA37461", "FMA37462", A::Flat, JointId::AnkleRight,
       {{"calcaneus", 0.50, 0.0, 0.10}}, {}, {"third metatarsal bone", 0.5, 0.0, 1.0}, 0.005, 2.0, 0.0, 0.20,
       "medial process of the calcaneal tuberosity, plantar aponeurosis",
       "middle phalanges of toes 2–5 (here: plantar metatarsal heads)"},
      {"abductor digiti minimi of foot", "FMA37451", "FMA37451", A::Fusiform, JointId::AnkleRight,
       {{"calcaneus", 1.0, 0.10, 0.10}}, {}, {"fifth metatarsal bone", 1.0, 0.30, 1.0}, 0.005, 1.4, 0.0, 0.15,
       "lateral and medial processes of the calcaneal tuberosity",
       "lateral base of the little toe's proximal phalanx (here: fifth metatarsal head)"},
      // ---- neck and deep back ----
      {"splenius capitis", "FMA22728", "FMA22729", A::Flat, JointId::Neck,
       {{"seventh cervical vertebra", 0.5, 0.5, 0.0}, {"second thoracic vertebra", 0.5, 0.5, 0.0}}, {},
       {"skull", 0.85, 0.28, 0.35}, 0.005, 2.2, 0.0, 0.0, "nuchal ligament, spines of C7–T3",
       "mastoid process and lateral superior nuchal line"},
      {"splenius cervicis", "FMA22726", "FMA22727", A::Flat, JointId::Neck,
       {{"fourth thoracic vertebra", 0.5, 0.5, 0.0}}, {}, {"axis", 1.0, 0.5, 0.5}, 0.004, 1.8, 0.0, 0.05,
       "spines of T3–T6", "posterior tubercles of the transverse processes of C1–C3"},
      {"semispinalis capitis", "FMA22876", "FMA22877", A::Flat, JointId::Neck,
       {{"third thoracic vertebra", 0.80, 0.5, 0.30}, {"seventh cervical vertebra", 0.8, 0.5, 0.3}}, {},
       {"skull", 0.60, 0.30, 0.02}, 0.006, 1.8, 0.0, 0.0, "transverse processes of C7–T6, articular processes C4–C6",
       "occipital bone between the superior and inferior nuchal lines"},
      {"scalenus anterior", "FMA13392", "FMA13393", A::Fusiform, JointId::Neck,
       {{"fourth cervical vertebra", 1.0, 0.5, 0.80}}, {}, {"first rib", 0.40, 0.60, 0.75}, 0.005, 1.3, 0.05, 0.08,
       "anterior tubercles of the transverse processes of C3–C6", "scalene tubercle of the first rib"},
      {"scalenus medius", "FMA13390", "FMA13391", A::Fusiform, JointId::Neck,
       {{"axis", 1.0, 0.5, 0.50}}, {}, {"first rib", 0.60, 0.70, 0.45}, 0.005, 1.4, 0.05, 0.05,
       "posterior tubercles of the transverse processes of C2–C7", "upper surface of the first rib behind the subclavian groove"},
      {"omohyoid", "FMA13348", "FMA13349", A::Fusiform, JointId::Neck,
       {{"scapula", 0.55, 1.0, 0.50}}, {{"clavicle", 0.30, 0.90, 0.20}}, {"hyoid bone", 0.75, 0.5, 0.7}, 0.003, 1.4,
       0.0, 0.05, "upper border of the scapula near the scapular notch", "lower border of the body of the hyoid"},
      {"sternohyoid", "FMA13346", "FMA13347", A::Flat, JointId::Neck,
       {{"manubrium", 0.70, 1.0, 0.30}}, {}, {"hyoid bone", 0.60, 0.3, 0.9}, 0.002, 3.0, 0.0, 0.0,
       "posterior manubrium and medial clavicle", "lower border of the body of the hyoid"},
      {"digastric", "FMA46292", "FMA46293", A::Fusiform, JointId::Neck,
       {{"skull", 0.80, 0.25, 0.40}}, {{"hyoid bone", 0.90, 0.5, 0.6}}, {"mandible", 0.55, 0.05, 0.98}, 0.004, 1.3,
       0.0, 0.05, "mastoid notch of the temporal bone (posterior belly)",
       "digastric fossa of the mandible (anterior belly), through the intermediate tendon at the hyoid"},
      {"mylohyoid", "FMA46321", "FMA46322", A::Flat, JointId::Neck,
       {{"mandible", 0.75, 0.30, 0.70}}, {}, {"hyoid bone", 0.50, 0.7, 0.8}, 0.0025, 4.0, 0.0, 0.0,
       "mylohyoid line of the mandible", "body of the hyoid and the median raphe"},
      // ---- face: muscles of mastication ----
      {"masseter", "FMA48996", "FMA48996", A::Pennate, JointId::Neck,
       {{"skull", 0.95, 0.40, 0.62}}, {}, {"mandible", 1.0, 0.15, 0.12}, 0.007, 2.0, 0.0, 0.0,
       "zygomatic arch and maxillary process of the zygomatic bone", "lateral ramus and angle of the mandible"},
      {"temporalis", "FMA49006", "FMA49006", A::Flat, JointId::Neck,
       {{"skull", 0.98, 0.72, 0.50}}, {}, {"mandible", 0.88, 0.95, 0.50}, 0.005, 3.0, 0.0, 0.10,
       "temporal fossa and temporal fascia", "coronoid process and anterior ramus of the mandible"},
  };
  return kTable;
}

std::string fma_id(std::string_view sided_name) {
  std::string name(sided_name);
  bool left = false;
  if (name.rfind("right ", 0) == 0) {
    name = name.substr(6);
  } else if (name.rfind("left ", 0) == 0) {
    name = name.substr(5);
    left = true;
  }
  for (const MuscleSpec& m : attachment_table()) {
    if (name == m.name) return left ? m.fma_left : m.fma_right;
  }
  // The muscles generate_muscles.cpp outlines around the limbs and under the trunk wall.
  static const std::map<std::string, std::pair<const char*, const char*>, std::less<>> kFmaOfOutlined = {
      {"deltoid", {"FMA32521", "FMA32521"}},
      {"biceps brachii", {"FMA37670", "FMA37670"}},
      {"brachialis", {"FMA37668", "FMA37669"}},
      {"triceps brachii", {"FMA37688", "FMA37688"}},
      {"brachioradialis", {"FMA38486", "FMA38487"}},
      {"pectoralis major", {"FMA9627", "FMA9627"}},
      {"latissimus dorsi", {"FMA13357", "FMA13357"}},
      {"trapezius", {"FMA9626", "FMA9626"}},
      {"serratus anterior", {"FMA13398", "FMA13399"}},
      {"rectus abdominis", {"FMA9628", "FMA9628"}},
      {"external oblique", {"FMA13336", "FMA13337"}},
      {"infraspinatus", {"FMA32547", "FMA32548"}},
      {"teres major", {"FMA32551", "FMA32552"}},
      {"erector spinae", {"FMA71302", "FMA71302"}},
      {"sternocleidomastoid", {"FMA13408", "FMA13409"}},
      {"gluteus maximus", {"FMA22328", "FMA22329"}},
      {"gluteus medius", {"FMA22330", "FMA22331"}},
      {"rectus femoris", {"FMA38928", "FMA38929"}},
      {"vastus lateralis", {"FMA38930", "FMA38931"}},
      {"vastus medialis", {"FMA38932", "FMA38933"}},
      {"sartorius", {"FMA22354", "FMA22355"}},
      {"adductor longus", {"FMA22456", "FMA22457"}},
      {"adductor magnus", {"FMA22459", "FMA22460"}},
      {"gracilis", {"FMA43883", "FMA43884"}},
      {"biceps femoris", {"FMA22356", "FMA22356"}},
      {"semitendinosus", {"FMA22358", "FMA22359"}},
      {"semimembranosus", {"FMA22448", "FMA22449"}},
      {"gastrocnemius", {"FMA22541", "FMA22541"}},
      {"soleus", {"FMA22558", "FMA22559"}},
      {"tibialis anterior", {"FMA22544", "FMA22545"}},
      {"fibularis longus", {"FMA22552", "FMA22553"}},
      {"diaphragm", {"FMA13295", "FMA13295"}},
  };
  const auto it = kFmaOfOutlined.find(name);
  if (it == kFmaOfOutlined.end()) return "";
  return left ? it->second.second : it->second.first;
}

}  // namespace anatomirror::anatomy::detail::muscles
