/*
 * pinpoint.h - C layout of Pinpoint's shared-memory messages (crate pinpoint-shm-types).
 *
 * Every struct matches the #[repr(C)] Rust type of the same name byte for byte; the test
 * shm-types/tests/c_header.rs compiles a program against this header and compares every
 * size and field offset with the Rust layout. Units: metres, radians, nanoseconds of
 * CLOCK_MONOTONIC. Quaternions are [x, y, z, w]. Transforms are named a_from_b.
 * iceoryx2 type names: "pinpoint::PenSample", "pinpoint::ObjectPose", "pinpoint::Grasp",
 * "pinpoint::GraspPreview", "pinpoint::Command", "pinpoint::TaughtGrasp".
 */
#ifndef PINPOINT_H
#define PINPOINT_H

#include <stdint.h>

#define PINPOINT_MESSAGE_VERSION 6u
#define PINPOINT_MAX_ALTERNATIVES 4

/* PenSample.status */
enum pinpoint_pen_status {
    PINPOINT_PEN_OK = 0,
    PINPOINT_PEN_OCCLUDED = 1,
    PINPOINT_PEN_TOO_FEW_SENSORS = 2,
    PINPOINT_PEN_DIVERGED = 3,
    PINPOINT_PEN_DISCONNECTED = 4,
    PINPOINT_PEN_DEGENERATE = 5
};

/* Grasp.gripper */
enum pinpoint_gripper_kind {
    PINPOINT_GRIPPER_NONE = 0,
    PINPOINT_GRIPPER_SUCTION = 1,
    PINPOINT_GRIPPER_PARALLEL_JAW = 2
};

/* GraspPreview.flags */
#define PINPOINT_PREVIEW_STALE (1u << 0)
#define PINPOINT_PREVIEW_NONE_WITHIN_EPSILON (1u << 1)
#define PINPOINT_PREVIEW_DEFAULT_OBJECT_POSE (1u << 2)
#define PINPOINT_PREVIEW_NO_COLLISION_FREE (1u << 3)
#define PINPOINT_PREVIEW_CHECKS_PENDING (1u << 4)

/* GraspPreview.refusal: what the gripper would hit on the approach (version 4) */
enum pinpoint_obstacle {
    PINPOINT_OBSTACLE_NONE = 0,
    PINPOINT_OBSTACLE_PART = 1,
    PINPOINT_OBSTACLE_BIN = 2,
    PINPOINT_OBSTACLE_TABLE = 3
};

/* Command.kind */
enum pinpoint_command_kind {
    PINPOINT_COMMAND_COMMIT = 1,
    PINPOINT_COMMAND_CLEAR = 2,
    PINPOINT_COMMAND_SELECT_ALTERNATIVE = 3,
    PINPOINT_COMMAND_NEXT_ALTERNATIVE = 4
};

/* One solved pen pose, tracker frame. Service "<prefix>/pen". */
typedef struct pinpoint_pen_sample {
    uint32_t version;
    uint32_t status;
    uint64_t seq;
    uint64_t t_sample_ns;
    uint64_t t_receive_ns;
    uint64_t t_publish_ns;
    double position_in_tracker[3];
    double quaternion_tracker_from_pen[4];
    double tip_in_tracker[3];
    double rms_residual_rad;
    uint32_t sensor_mask;
    uint32_t station_mask;
    uint32_t sweeps_used;
    uint32_t buttons;
    double tip_sigma_m;       /* version 6: the tip's standard deviation (m) */
    uint32_t sweep_station;   /* version 6: the station whose sweep this is */
    uint32_t angles_rejected; /* version 6: this sweep's angles the gate rejected */
} pinpoint_pen_sample;

/* Pose of a part in the work-cell camera frame. Service "<prefix>/object_pose". */
typedef struct pinpoint_object_pose {
    uint32_t version;
    uint32_t object_id;
    uint64_t seq;
    uint64_t t_ns;
    double position_in_camera[3];
    double quaternion_camera_from_object[4];
} pinpoint_object_pose;

/* One re-scored grasp, object and robot frame; grasp z axis = approach direction.
 * Pre-grasp and retreat: positions behind the grasp on the approach axis (m), at the
 * cell's approach_distance_m and retreat_distance_m, with the grasp's orientation. */
typedef struct pinpoint_grasp {
    uint32_t gripper;
    uint32_t view;
    float pixel_uv[2];
    uint32_t candidate_index;
    uint32_t symmetry_copy; /* 0: as stored; k: moved by the part's k-th symmetry (version 4) */
    double position_in_object[3];
    double quaternion_object_from_grasp[4];
    double position_in_robot[3];
    double quaternion_robot_from_grasp[4];
    double width_m;
    double quality;
    double distance_m;
    double ugm;
    double pre_grasp_in_object[3];
    double retreat_in_object[3];
    double pre_grasp_in_robot[3];
    double retreat_in_robot[3];
} pinpoint_grasp;

/* The selector's answer to one pen sample. Service "<prefix>/preview". */
typedef struct pinpoint_grasp_preview {
    uint32_t version;
    uint32_t flags;
    uint64_t seq;
    uint64_t pen_seq;
    uint64_t t_sample_ns;
    uint64_t t_pen_publish_ns;
    uint64_t t_receive_ns;
    uint64_t t_publish_ns;
    uint32_t object_id;
    uint32_t candidates_examined;
    uint32_t alternatives_count;
    float epsilon_m;
    double tip_in_object[3];
    double nearest_distance_m;
    pinpoint_grasp best;
    pinpoint_grasp alternatives[PINPOINT_MAX_ALTERNATIVES];
    uint64_t pen_samples_too_old; /* samples dropped for age this selector run (version 2) */
    uint32_t candidates_refused; /* refused for a collision on the approach (version 4) */
    uint32_t refusal; /* pinpoint_obstacle of the best refused candidate ranked above best */
    uint32_t refused_candidate_index; /* UINT32_MAX when refusal is NONE */
    float refused_ugm;
    uint32_t selected_alternative; /* what a commit stores: 0 best, n alternatives[n-1] (version 5) */
    uint32_t _reserved;
} pinpoint_grasp_preview;

/* Operator command. Service "<prefix>/command". */
typedef struct pinpoint_command {
    uint32_t version;
    uint32_t kind;
    uint64_t seq;
    uint64_t t_ns;
    uint32_t argument;
    uint32_t _reserved;
} pinpoint_command;

/* A committed grasp. Service "<prefix>/taught". */
typedef struct pinpoint_taught_grasp {
    uint32_t version;
    uint32_t object_id;
    uint64_t seq;
    uint64_t t_commit_ns;
    uint64_t pen_seq;
    double guess_in_object[3];
    uint32_t library_index;
    uint32_t status; /* 0 stored, 1 no grasp near the pen yet, 2 library write failed */
    pinpoint_grasp grasp;
} pinpoint_taught_grasp;

/* Quality of service every Pinpoint service is opened with (Rust: `pinpoint_ipc::qos`,
 * checked against this header by its tests). Each name is a publish-subscribe service with
 * safe overflow (a full subscriber loses its oldest sample) plus an event service of the
 * same name; iceoryx2 refuses to open an existing service with larger limits than it was
 * created with, so a process that comes first must use these values. */
#define PINPOINT_QOS_SUBSCRIBER_BUFFER 64
#define PINPOINT_QOS_HISTORY 0
#define PINPOINT_QOS_SUBSCRIBER_BORROWED 4
#define PINPOINT_QOS_PUBLISHER_LOANED 2
#define PINPOINT_QOS_MAX_PUBLISHERS 8
#define PINPOINT_QOS_MAX_SUBSCRIBERS 16
#define PINPOINT_QOS_MAX_NODES 48
#define PINPOINT_QOS_MAX_NOTIFIERS 16
#define PINPOINT_QOS_MAX_LISTENERS 16

#endif /* PINPOINT_H */
