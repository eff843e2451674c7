"""Training data from marker-based sessions (paper §III-B, ALGORITHMS.md §7).

A lab records subjects with its marker-based system and synchronised, calibrated video cameras at once; this
package turns those recordings into labelled images for the 67-keypoint model:

- :mod:`.labels`: the mocap interpolated to each video frame's mid-exposure, projected into every camera,
  visibility (inside the image, optionally self-occlusion), the 12 wild joint centres added from the markers;
- :mod:`.removal`: a disc per projected marker (its size at its distance plus a margin for base and shadow),
  inpainted (OpenCV by default, any :class:`~.removal.Inpainter` as a plug-in);
- :mod:`.blur`: other people blurred inside smooth-edged boxes that never reach into the subject's box;
- :mod:`.boxes`: the subject's box from volumes around head, hands and feet projected to 2D;
- :mod:`.coco`: COCO keypoint documents with 67 keypoints, and COCO-WholeBody mapped to the 27 wild ones;
- :mod:`.sampler`: batches mixing lab and wild images at a set ratio;
- :mod:`.render`: SIMULATED frames drawn from real mocap (there is no real video with markers here);
- :mod:`.build`: one view's frame through all of the above.
"""
