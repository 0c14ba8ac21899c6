"""Stand-in for BoT-SORT's tracker/bot_sort.py (layout and update() call order; see README.md). No ReID."""
import numpy as np

from tracker import matching
from tracker.basetrack import BaseTrack, TrackState
from tracker.gmc import GMC
from tracker.kalman_filter import KalmanFilter


class STrack(BaseTrack):
    shared_kalman = KalmanFilter()

    def __init__(self, tlwh, score, feat=None, feat_history=50):
        self._tlwh = np.asarray(tlwh, dtype=np.float64)
        self.kalman_filter = None
        self.mean, self.covariance = None, None
        self.is_activated = False
        self.score = score
        self.tracklet_len = 0
        self.smooth_feat = None
        self.curr_feat = None
        if feat is not None:
            raise NotImplementedError("stand-in: ReID features are not modelled")

    def predict(self):
        m = self.mean.copy()
        if self.state != TrackState.Tracked:
            m[6] = 0
            m[7] = 0
        self.mean, self.covariance = self.kalman_filter.predict(m, self.covariance)

    @staticmethod
    def multi_predict(stracks):
        if len(stracks) == 0:
            return
        means = np.asarray([s.mean.copy() for s in stracks])
        covs = np.asarray([s.covariance for s in stracks])
        for k, s in enumerate(stracks):
            if s.state != TrackState.Tracked:
                means[k][6] = 0
                means[k][7] = 0
        means, covs = STrack.shared_kalman.multi_predict(means, covs)
        for s, m, c in zip(stracks, means, covs):
            s.mean, s.covariance = m, c

    @staticmethod
    def multi_gmc(stracks, H=np.eye(2, 3)):
        if len(stracks) == 0:
            return
        A = np.kron(np.eye(4), H[:2, :2])  # the official 8x8 transform
        for s in stracks:
            m = A @ s.mean
            m[:2] += H[:2, 2]
            s.mean, s.covariance = m, A @ s.covariance @ A.T

    def activate(self, kalman_filter, frame_id):
        self.kalman_filter = kalman_filter
        self.track_id = self.next_id()
        self.mean, self.covariance = self.kalman_filter.initiate(self.tlwh_to_xywh(self._tlwh))
        self.tracklet_len = 0
        self.state = TrackState.Tracked
        if frame_id == 1:
            self.is_activated = True
        self.frame_id = frame_id
        self.start_frame = frame_id

    def re_activate(self, new_track, frame_id, new_id=False):
        self.mean, self.covariance = self.kalman_filter.update(
            self.mean, self.covariance, self.tlwh_to_xywh(new_track.tlwh))
        self.tracklet_len = 0
        self.state = TrackState.Tracked
        self.is_activated = True
        self.frame_id = frame_id
        if new_id:
            self.track_id = self.next_id()
        self.score = new_track.score

    def update(self, new_track, frame_id):
        self.frame_id = frame_id
        self.tracklet_len += 1
        self.mean, self.covariance = self.kalman_filter.update(
            self.mean, self.covariance, self.tlwh_to_xywh(new_track.tlwh))
        self.state = TrackState.Tracked
        self.is_activated = True
        self.score = new_track.score

    @property
    def tlwh(self):
        if self.mean is None:
            return self._tlwh.copy()
        box = self.mean[:4].copy()
        box[:2] -= box[2:] / 2
        return box

    @property
    def tlbr(self):
        box = self.tlwh.copy()
        box[2:] += box[:2]
        return box

    @staticmethod
    def tlwh_to_xywh(tlwh):
        box = np.asarray(tlwh).copy()
        box[:2] += box[2:] / 2
        return box

    @staticmethod
    def tlbr_to_tlwh(tlbr):
        box = np.asarray(tlbr).copy()
        box[2:] -= box[:2]
        return box


class BoTSORT(object):
    def __init__(self, args, frame_rate=30):
        self.tracked_stracks = []
        self.lost_stracks = []
        self.removed_stracks = []
        BaseTrack.clear_count()
        self.frame_id = 0
        self.args = args
        self.track_high_thresh = args.track_high_thresh
        self.track_low_thresh = args.track_low_thresh
        self.new_track_thresh = args.new_track_thresh
        self.buffer_size = int(frame_rate / 30.0 * args.track_buffer)
        self.max_time_lost = self.buffer_size
        self.kalman_filter = KalmanFilter()
        self.proximity_thresh = args.proximity_thresh
        self.appearance_thresh = args.appearance_thresh
        if args.with_reid:
            raise NotImplementedError("stand-in: ReID is not modelled")
        self.gmc = GMC(method=args.cmc_method, downscale=2, verbose=[args.name, args.ablation])

    def _apply(self, pairs, tracks, dets, activated, refind):
        for it, idet in pairs:
            track, det = tracks[it], dets[idet]
            if track.state == TrackState.Tracked:
                track.update(det, self.frame_id)
                activated.append(track)
            else:
                track.re_activate(det, self.frame_id, new_id=False)
                refind.append(track)

    def update(self, output_results, img):
        self.frame_id += 1
        activated, refind, lost, removed = [], [], [], []

        if len(output_results):
            if output_results.shape[1] == 5:
                scores = output_results[:, 4]
            else:
                scores = output_results[:, 4] * output_results[:, 5]
            bboxes = output_results[:, :4]
            keep = scores > self.track_low_thresh  # drop everything below the low threshold first
            bboxes, scores = bboxes[keep], scores[keep]
            high = scores > self.args.track_high_thresh
            dets, scores_keep = bboxes[high], scores[high]
        else:
            bboxes = scores = dets = scores_keep = np.zeros((0,))

        detections = [STrack(STrack.tlbr_to_tlwh(b), s) for b, s in zip(dets, scores_keep)]
        unconfirmed = [t for t in self.tracked_stracks if not t.is_activated]
        confirmed = [t for t in self.tracked_stracks if t.is_activated]

        # first association
        strack_pool = joint_stracks(confirmed, self.lost_stracks)
        STrack.multi_predict(strack_pool)
        warp = self.gmc.apply(img, dets)
        STrack.multi_gmc(strack_pool, warp)
        STrack.multi_gmc(unconfirmed, warp)
        ious_dists = matching.iou_distance(strack_pool, detections)
        ious_dists_mask = ious_dists > self.proximity_thresh  # used by the ReID branch only
        if not self.args.mot20:
            ious_dists = matching.fuse_score(ious_dists, detections)
        dists = ious_dists
        matches, u_track, u_detection = matching.linear_assignment(dists, thresh=self.args.match_thresh)
        self._apply(matches, strack_pool, detections, activated, refind)

        # second association
        if len(scores):
            second = np.logical_and(scores > self.args.track_low_thresh, scores < self.args.track_high_thresh)
            detections_second = [STrack(STrack.tlbr_to_tlwh(b), s) for b, s in zip(bboxes[second], scores[second])]
        else:
            detections_second = []
        r_tracked = [strack_pool[i] for i in u_track if strack_pool[i].state == TrackState.Tracked]
        dists = matching.iou_distance(r_tracked, detections_second)
        matches, u_track, _ = matching.linear_assignment(dists, thresh=0.5)
        self._apply(matches, r_tracked, detections_second, activated, refind)
        for it in u_track:
            track = r_tracked[it]
            if not track.state == TrackState.Lost:
                track.mark_lost()
                lost.append(track)

        # unconfirmed tracks
        detections = [detections[i] for i in u_detection]
        ious_dists = matching.iou_distance(unconfirmed, detections)
        if not self.args.mot20:
            ious_dists = matching.fuse_score(ious_dists, detections)
        matches, u_unconfirmed, u_detection = matching.linear_assignment(ious_dists, thresh=0.7)
        for it, idet in matches:
            unconfirmed[it].update(detections[idet], self.frame_id)
            activated.append(unconfirmed[it])
        for it in u_unconfirmed:
            unconfirmed[it].mark_removed()
            removed.append(unconfirmed[it])

        for inew in u_detection:
            track = detections[inew]
            if track.score < self.new_track_thresh:
                continue
            track.activate(self.kalman_filter, self.frame_id)
            activated.append(track)

        for track in self.lost_stracks:
            if self.frame_id - track.end_frame > self.max_time_lost:
                track.mark_removed()
                removed.append(track)

        self.tracked_stracks = [t for t in self.tracked_stracks if t.state == TrackState.Tracked]
        self.tracked_stracks = joint_stracks(self.tracked_stracks, activated)
        self.tracked_stracks = joint_stracks(self.tracked_stracks, refind)
        self.lost_stracks = sub_stracks(self.lost_stracks, self.tracked_stracks)
        self.lost_stracks.extend(lost)
        self.lost_stracks = sub_stracks(self.lost_stracks, self.removed_stracks)
        self.removed_stracks.extend(removed)
        self.tracked_stracks, self.lost_stracks = remove_duplicate_stracks(self.tracked_stracks, self.lost_stracks)
        return list(self.tracked_stracks)  # the official code returns non-activated tracks too


def joint_stracks(a, b):
    seen = {t.track_id for t in a}
    out = list(a)
    for t in b:
        if t.track_id not in seen:
            seen.add(t.track_id)
            out.append(t)
    return out


def sub_stracks(a, b):
    drop = {t.track_id for t in b}
    kept = {}
    for t in a:
        kept[t.track_id] = t
    return [t for tid, t in kept.items() if tid not in drop]


def remove_duplicate_stracks(a, b):
    pdist = matching.iou_distance(a, b)
    pa, pb = np.where(pdist < 0.15)
    dupa, dupb = set(), set()
    for p, q in zip(pa, pb):
        if a[p].frame_id - a[p].start_frame > b[q].frame_id - b[q].start_frame:
            dupb.add(q)
        else:
            dupa.add(p)
    return [t for i, t in enumerate(a) if i not in dupa], [t for i, t in enumerate(b) if i not in dupb]
