// The Controller applies actions to the AppState and to the services behind it (tasks, camera,
// machine, calibration), always on the UI thread and without waiting: anything slow is handed to
// a worker whose result comes back later. Every action gets a verdict in state.action_log; a
// rejected one also raises a visible notice.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "gui/app/action.h"
#include "gui/app/action_queue.h"
#include "gui/app/arm_board.h"
#include "gui/app/goto_planner.h"
#include "gui/app/hand_eye_poses.h"
#include "gui/app/app_state.h"
#include "gui/app/reach_checker.h"
#include "gui/app/rig_board.h"
#include "gui/app/services.h"
#include "robot/approach_planner.h"

namespace anthesis::gui {

// What the Controller knows of a panel (the panels themselves live with the ImGui code).
struct PanelInfo {
  std::string id;     // "camera"
  std::string title;  // "Camera"
  DockArea default_area = DockArea::kLeft;
  bool default_visible = true;
};

// Default visibility, areas and front tabs for the given panels.
void ResetLayoutState(AppState& state, const std::vector<PanelInfo>& panels);

class Controller {
 public:
  Controller(AppState& state, std::vector<PanelInfo> panels, Services& services);

  // Applies the queued actions in order and records their verdicts.
  void Process(std::vector<QueuedAction> queued);
  // Applies one action now (shortcuts and tests); returns and records the verdict.
  Status Apply(const Action& action, uint64_t sequence = 0);

  // Once a frame, before the panels draw: pulls workers' results into the state and expires
  // toasts.
  void Update();

  // Requests the frame benchmark's measurements (the frame loop feeds them).
  void RecordFrame(const FrameTiming& timing);
  void RecordFrame(double frame_ms, double scene_ms, double ui_ms);  // build = ui_ms

  // Makes `profile` the station's rig: controllers, scene structure and pose.
  void InstallRig(std::shared_ptr<const robot::RigProfile> profile);

  const std::vector<PanelInfo>& panels() const { return panels_; }

 private:
  Status Handle(const actions::Quit&);
  Status Handle(const actions::ShowPanel&);
  Status Handle(const actions::FocusPanel&);
  Status Handle(const actions::MovePanel&);
  Status Handle(const actions::ResetLayout&);
  Status Handle(const actions::SetLayout&);
  Status Handle(const actions::SetSetting&);
  Status Handle(const actions::SaveSettings&);
  Status Handle(const actions::SetViewPreset&);
  Status Handle(const actions::OrbitView&);
  Status Handle(const actions::SelectFlower&);
  Status Handle(const actions::SelectFlowerAt&);
  Status Handle(const actions::SelectLocatedFlower&);
  Status Handle(const actions::CancelTask&);
  Status Handle(const actions::DismissToasts&);
  Status Handle(const actions::RunFrameBenchmark&);
  Status Handle(const actions::LoadRig&);
  Status Handle(const actions::OpenCamera&);
  Status Handle(const actions::CloseCamera&);
  Status Handle(const actions::PauseCamera&);
  Status Handle(const actions::StepCamera&);

  void UpdateCamera();

  Status Handle(const actions::ConnectMachine&);
  Status Handle(const actions::DisconnectMachine&);
  Status Handle(const actions::HomeMachine&);
  Status Handle(const actions::UnlockMachine&);
  Status Handle(const actions::FeedHold&);
  Status Handle(const actions::ResumeMachine&);
  Status Handle(const actions::SoftReset&);
  Status Handle(const actions::JogStep&);
  Status Handle(const actions::JogStart&);
  Status Handle(const actions::JogStop&);
  Status Handle(const actions::StopAll&);
  Status Handle(const actions::SendLine&);
  Status Handle(const actions::TrustPosition&);
  Status Handle(const actions::EndEffector&);
  Status Handle(const actions::WindowFocus&);

  void UpdateMachine();

  Status Handle(const actions::CalibStart&);
  Status Handle(const actions::CalibStop&);
  Status Handle(const actions::CalibCapture&);
  Status Handle(const actions::CalibAutoCapture&);
  Status Handle(const actions::CalibRemoveView&);
  Status Handle(const actions::CalibClearViews&);
  Status Handle(const actions::CalibSolve&);
  Status Handle(const actions::CalibCancel&);
  Status Handle(const actions::CalibSave&);
  Status RequireCalibration() const;
  void UpdateCalibration();

  Status Handle(const actions::CalibRigRun&);
  Status Handle(const actions::CalibRigCancel&);
  Status Handle(const actions::CalibRigSave&);
  Status Handle(const actions::CalibRigTouchOff&);
  Status Handle(const actions::CalibRigOrigin&);
  void UpdateRigCalibration();
  // The profile camera the camera-to-rig step works with (the Camera panel's), or why none.
  Expected<const robot::CameraProfile*> RigStepCamera() const;
  // The tool tip in the carriage frame: the arm's tool point at its current joints, else the
  // end-effector's carriage_from_tool; or why the profile gives none.
  Expected<Eigen::Vector3d> ToolTipInCarriage() const;
  // The step's camera, mounting key and (simulated sources) truth into state_.calibration_rig.
  void DescribeRigStepCamera(const robot::CameraProfile& camera);
  void FailRigCalibration(const std::string& why);
  void StartRigSolve();
  // Refuses gantry motion while the camera-to-rig step drives the gantry.
  Status RequireGantryFree() const;

  Status Handle(const actions::CalibHandEyeRun&);
  Status Handle(const actions::CalibHandEyeCancel&);
  Status Handle(const actions::CalibHandEyeSave&);
  void UpdateHandEye();
  void FailHandEye(const std::string& why);
  bool HandEyeFrameAtPose(int64_t after_us) const;
  // Writes a result file the wizard saves, with a one-line error when it cannot.
  static Status SaveResultFile(const std::string& path, const std::string& text);
  // "" when a captured frame has the calibrated camera's size, else why not (one line).
  static std::string FrameSizeMismatch(const cv::Mat& image, const calibration::CameraModel& model);
  void StartHandEyePlanning();
  void StartHandEyeSolve();
  // Refuses arm motion while the hand-eye step drives the arm.
  Status RequireArmFree() const;

  Status Handle(const actions::GoToFlower&);
  Status Handle(const actions::CapturePair&);
  void UpdatePair();
  void FailPair(const std::string& why);
  // Whether a frame was taken with the gantry at `position` (exact for simulated frames).
  bool FrameAt(const robot::Frame& frame, const robot::CameraProfile& camera, const std::map<char, double>& position);
  void StartPairCompute(PairInput input, const std::string& second_view_spec);
  // The 3D markers, reachability and the selected flower's approach path from the pair's flowers.
  // Reachability comes from the reach checker's worker: markers show "checking" until the
  // verdict for the rig's current pose arrives.
  void RefreshSceneFlowers();
  // Once a frame: applies the reach checker's result when it is for the current pose and flowers.
  void UpdateReach();
  // Sets a marker's reachability from `reach`, or "checking" when it has no verdict for it.
  static void ApplyReach(SceneFlower& marker, const ReachResult* reach);
  // The controller's profile entry, or an error naming the known ones.
  Expected<const robot::ControllerProfile*> ControllerProfile(const std::string& name) const;
  // A connected client, or why not.
  Expected<robot::GrblClient*> ConnectedClient(const std::string& name);
  // The controllers an action addresses ("all" = every connected one).
  Expected<std::vector<std::string>> Addressed(const std::string& name, bool connected_only);
  double JogFeed(const robot::ControllerProfile& controller, char axis, double requested) const;
  // The arm's joint origins (base -> flange, then the tool point) in the carriage frame for the
  // current joints, from the kinematics; nullopt without an arm or kinematics.
  std::optional<std::vector<Eigen::Vector3d>> ArmPointsInCarriage() const;
  robot::JointAngles CurrentArmJoints() const;  // DH angles from the arm controller's axes
  // What go-to planning needs, copied for a worker.
  PlanningInputs CurrentPlanningInputs() const;
  // Go to a flower: plans on a worker (gui/app/goto_planner.h); the plan comes back to
  // AdoptGotoPlan on the UI thread, which starts the move when asked to.
  Status StartGotoPlanning(int flower_id, bool then_move);
  void AdoptGotoPlan(const Expected<GotoPlanView>& plan, const PlanningInputs& inputs, int flower_id, bool then_move);
  bool GotoPlanIsCurrent(int flower_id) const;  // the shown plan was made from the rig as it stands
  Status GotoPreconditions();
  Status StartGotoMove();  // runs state_.goto_plan
  Status Handle(const actions::PlanGoto&);
  void UpdateGoto();
  void FailGoto(const std::string& why);

  Status RequirePanel(const std::string& id) const;

  AppState& state_;
  std::vector<PanelInfo> panels_;
  Services& services_;
  TaskRunner& tasks_;
  CameraOptions sent_camera_options_;
  bool camera_options_sent_ = false;
  std::string reported_camera_error_;
  std::set<std::string> jogs_held_;                  // continuous jogs the operator is holding
  std::map<std::string, std::string> reported_link_;  // last link state told, per controller
  std::map<std::string, int> reported_alarm_;
  uint64_t posed_status_total_ = 0;                   // status reports behind the scene's pose
  bool posed_once_ = false;
  AxisPositions posed_gantry_;                        // the pose the 3D view shows
  std::array<double, 6> posed_arm_joints_{};
  double ports_listed_at_s_ = -1e9;

  // The view-pair capture, stepped once a frame (never waiting on the UI thread).
  struct PairCapture {
    enum class Phase { kIdle, kFirstView, kMoving, kSecondView, kComputing };
    Phase phase = Phase::kIdle;
    double phase_started_s = 0.0;
    int64_t wait_after_us = 0;  // the next frame must be newer than this
    bool binocular = false;
    std::string camera;         // profile camera of the first view
    std::shared_ptr<const CameraSnapshot> first;
    std::map<char, double> first_position;
    std::map<char, double> target;
    std::optional<robot::CommandFuture> move;
    double last_pose_gap_mm = 0.0;  // between the move and the newest frame's pose
  };
  PairCapture pair_;

  // The camera-to-rig step's capture sequence, stepped once a frame like the view pair.
  struct RigCapture {
    enum class Phase { kIdle, kMoving, kSettling, kSolving };
    Phase phase = Phase::kIdle;
    double phase_started_s = 0.0;
    int64_t wait_after_us = 0;
    std::string camera;
    calibration::CameraModel model;
    calibration::ChessboardSpec board;
    bool board_on_carriage = false;
    std::map<char, double> start;
    std::vector<std::map<char, double>> poses;
    size_t next = 0;  // the pose being reached
    double feed = 0.0;
    std::optional<robot::CommandFuture> move;
    std::vector<cv::Mat> images;  // one per visited pose
    int task_id = -1;
  };
  RigCapture rig_capture_;

  // The hand-eye step's capture sequence, stepped once a frame like the camera-to-rig step.
  struct HandEyeCapture {
    enum class Phase { kIdle, kStartView, kPlanning, kMoving, kSettling, kSolving };
    Phase phase = Phase::kIdle;
    HandEyePlanInput plan_input;  // the planning's input, waiting for a view taken at the start pose
    double phase_started_s = 0.0;
    int64_t wait_after_us = 0;
    std::string camera;
    calibration::CameraModel model;
    calibration::ChessboardSpec board;
    AxisPositions gantry;
    std::vector<robot::JointAngles> poses;
    std::vector<std::string> lines;
    std::string back_line;  // to the start pose at the end
    size_t next = 0;
    std::optional<robot::CommandFuture> move;
    std::vector<cv::Mat> images;
    std::vector<robot::JointAngles> reached;  // the joints reported at each capture
    int task_id = -1;
  };
  HandEyeCapture hand_eye_;

  // The go-to-flower sequence: the gantry move, then the arm's joint move.
  struct GotoRun {
    enum class Phase { kIdle, kGantry, kArm };
    Phase phase = Phase::kIdle;
    double phase_started_s = 0.0;
    std::optional<robot::CommandFuture> move;
  };
  GotoRun goto_;
  std::optional<PlanningInputs> goto_plan_inputs_;  // what the shown plan was made from
  std::optional<RigBoardTarget> rig_board_;  // where the open "rigboard" source placed its board
  std::optional<ArmBoardTarget> arm_board_;  // the open "armboard" source's board on the flange
  int64_t calib_submitted_sequence_ = -1;  // camera snapshot last handed to the calibration worker
  int calib_reported_capture_ = -1;
  int selected_for_path_ = -2;
  std::vector<double> reach_pose_key_;  // carriage and arm pose the markers' reachability is for
  ReachChecker reach_checker_;
  std::optional<PlanningInputs> reach_submitted_;  // what the newest submitted check is for
  uint64_t reach_request_ = 0;                     // its number
  std::optional<ReachResult> reach_;               // the result the markers show
  std::vector<double> recent_frame_ms_;  // rolling window for the status bar's fps
};

}  // namespace anthesis::gui
