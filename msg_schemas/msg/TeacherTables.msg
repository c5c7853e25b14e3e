# One present teacher's tables, flattened row-major with the shape of LearnerStatus.
string teacher_id
float64[] q
float64[] f
uint32 feedback_count
