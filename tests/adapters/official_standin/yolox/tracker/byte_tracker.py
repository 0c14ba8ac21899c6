"""Stand-in for ByteTrack's yolox/tracker/byte_tracker.py (layout and update() call order; see README.md)."""
import numpy as np

from yolox.tracker import matching
from .basetrack import BaseTrack, TrackState
from .kalman_filter import KalmanFilter


class STrack(BaseTrack):
    shared_kalman = KalmanFilter()

    def __init__(self, tlwh, score):
        self._tlwh = np.asarray(tlwh, dtype=np.float64)
        self.kalman_filter = None
        self.mean, self.covariance = None, None
        self.is_activated = False
        self.score = score
        self.tracklet_len = 0

    def predict(self):
        m = self.mean.copy()
        if self.state != TrackState.Tracked:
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
                means[k][7] = 0
        means, covs = STrack.shared_kalman.multi_predict(means, covs)
        for s, m, c in zip(stracks, means, covs):
            s.mean, s.covariance = m, c

    def activate(self, kalman_filter, frame_id):
        self.kalman_filter = kalman_filter
        self.track_id = self.next_id()
        self.mean, self.covariance = self.kalman_filter.initiate(self.tlwh_to_xyah(self._tlwh))
        self.tracklet_len = 0
        self.state = TrackState.Tracked
        if frame_id == 1:
            self.is_activated = True
        self.frame_id = frame_id
        self.start_frame = frame_id

    def re_activate(self, new_track, frame_id, new_id=False):
        self.mean, self.covariance = self.kalman_filter.update(
            self.mean, self.covariance, self.tlwh_to_xyah(new_track.tlwh))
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
            self.mean, self.covariance, self.tlwh_to_xyah(new_track.tlwh))
        self.state = TrackState.Tracked
        self.is_activated = True
        self.score = new_track.score

    @property
    def tlwh(self):
        if self.mean is None:
            return self._tlwh.copy()
        box = self.mean[:4].copy()
        box[2] *= box[3]
        box[:2] -= box[2:] / 2
        return box

    @property
    def tlbr(self):
        box = self.tlwh.copy()
        box[2:] += box[:2]
        return box

    @staticmethod
    def tlwh_to_xyah(tlwh):
        box = np.asarray(tlwh).copy()
        box[:2] += box[2:] / 2
        box[2] /= box[3]
        return box

    @staticmethod
    def tlbr_to_tlwh(tlbr):
        box = np.asarray(tlbr).copy()
        box[2:] -= box[:2]
        return box


class BYTETracker(object):
    def __init__(self, args, frame_rate=30):
        self.tracked_stracks = []
        self.lost_stracks = []
        self.removed_stracks = []
        self.frame_id = 0
        self.args = args
        self.det_thresh = args.track_thresh + 0.1
        self.buffer_size = int(frame_rate / 30.0 * args.track_buffer)
        self.max_time_lost = self.buffer_size
        self.kalman_filter = KalmanFilter()

    def _apply(self, pairs, tracks, dets, activated, refind):
        for it, idet in pairs:
            track, det = tracks[it], dets[idet]
            if track.state == TrackState.Tracked:
                track.update(det, self.frame_id)
                activated.append(track)
            else:
                track.re_activate(det, self.frame_id, new_id=False)
                refind.append(track)

    def update(self, output_results, img_info, img_size):
        self.frame_id += 1
        activated, refind, lost, removed = [], [], [], []

        if output_results.shape[1] == 5:
            scores, bboxes = output_results[:, 4], output_results[:, :4]
        else:  # raw YOLOX rows (obj, cls confidences)
            scores, bboxes = output_results[:, 4] * output_results[:, 5], output_results[:, :4]
        scale = min(img_size[0] / float(img_info[0]), img_size[1] / float(img_info[1]))
        bboxes = bboxes / scale

        high = scores > self.args.track_thresh
        second = np.logical_and(scores > 0.1, scores < self.args.track_thresh)
        detections = [STrack(STrack.tlbr_to_tlwh(b), s) for b, s in zip(bboxes[high], scores[high])]

        unconfirmed = [t for t in self.tracked_stracks if not t.is_activated]
        confirmed = [t for t in self.tracked_stracks if t.is_activated]

        # first association (high-score boxes)
        strack_pool = joint_stracks(confirmed, self.lost_stracks)
        STrack.multi_predict(strack_pool)
        dists = matching.iou_distance(strack_pool, detections)
        if not self.args.mot20:
            dists = matching.fuse_score(dists, detections)
        matches, u_track, u_detection = matching.linear_assignment(dists, thresh=self.args.match_thresh)
        self._apply(matches, strack_pool, detections, activated, refind)

        # second association (low-score boxes, IoU only)
        detections_second = [STrack(STrack.tlbr_to_tlwh(b), s) for b, s in zip(bboxes[second], scores[second])]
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
        dists = matching.iou_distance(unconfirmed, detections)
        if not self.args.mot20:
            dists = matching.fuse_score(dists, detections)
        matches, u_unconfirmed, u_detection = matching.linear_assignment(dists, thresh=0.7)
        for it, idet in matches:
            unconfirmed[it].update(detections[idet], self.frame_id)
            activated.append(unconfirmed[it])
        for it in u_unconfirmed:
            unconfirmed[it].mark_removed()
            removed.append(unconfirmed[it])

        # new tracks
        for inew in u_detection:
            track = detections[inew]
            if track.score < self.det_thresh:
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
        return [t for t in self.tracked_stracks if t.is_activated]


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
